// Motion capture files (OpenSim TRC, the CSV variant) read by ParseMarkerFile, as uploads to
// PUT /v1/hands/{hand}/mocap are. A parse refuses with a 4xx problem or gives trajectories
// whose tables agree in size; the lookups and the TRC writer work on whatever it gave.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/mocap/marker_trajectories.h"
#include "tests/fuzz/fuzz_checks.h"

using handkin::fuzz::Check;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = handkin::fuzz::AsText(data, size);
  const handkin::StatusOr<handkin::MarkerTrajectories> m = handkin::ParseMarkerFile(text);
  if (!m.ok()) {
    handkin::fuzz::CheckRefusal(m.status(), "ParseMarkerFile");
    return 0;
  }
  Check(m->frames.size() == m->times.size(), "a time per frame");
  Check(m->frames.size() == m->positions.size(), "positions per frame");
  for (const auto& row : m->positions) {
    Check(row.size() == m->markers.size(), "a position per marker in every frame");
  }
  for (size_t k = 0; k < m->markers.size(); ++k) {
    const auto index = m->MarkerIndex(m->markers[k]);
    Check(index.has_value(), "every marker is found by its name");
  }
  for (size_t f = 0; f < m->frames.size(); ++f) {
    Check(m->FrameIndex(m->frames[f]).has_value(), "every frame is found by its number");
    (void)m->FrameAtTime(m->times[f]);
  }
  (void)m->FrameAtTime(0.0);
  (void)m->FrameAtTime(1e300);
  (void)m->FrameAtTime(-1e300);
  (void)handkin::WriteTrc(*m, "fuzz.trc");
  handkin::fuzz::Say(handkin::MarkerFileFormat(text),
                     std::to_string(m->markers.size()) + " markers, " +
                         std::to_string(m->frames.size()) + " frames");
  return 0;
}
