// Optical motion capture in: marker trajectories as labs export them (Section II-F: three
// retro-reflective markers per finger segment, e.g. from a Vicon system).
//
// Formats, told by their first bytes:
//   TRC  OpenSim's marker file ("PathFileType 4 (X/Y/Z) name.trc", a row of DataRate ...
//        OrigNumFrames names and one of their values, "Frame# Time M1 . . M2 ...", the
//        "X1 Y1 Z1 X2 ..." row, an optional blank line, then one row per frame). Tab or
//        blank separated, CRLF or LF; units mm, cm or m; a missing marker is an empty field
//        (tab-separated files) or NaN.
//   CSV  a header "Frame,Time,<marker>_X,<marker>_Y,<marker>_Z,..." (X/Y/Z in any case),
//        then one row per frame; millimetres unless a first line "# units=m" (or cm) says
//        otherwise; a missing marker is an empty field or NaN.
// Everything is converted to millimetres. Problems are kInvalidArgument with reason
// "mocap-invalid" and a message naming the line.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/util/status.h"

namespace handkin {

struct MarkerTrajectories {
  double rate_hz = 0;  // 0 when the file does not say (CSV)
  std::vector<std::string> markers;
  std::vector<int64_t> frames;  // frame numbers as in the file
  std::vector<double> times;    // seconds
  // positions[f][m]: marker m in frame f (mm); NaN components where it was not seen.
  std::vector<std::vector<Eigen::Vector3d>> positions;

  std::optional<size_t> MarkerIndex(std::string_view name) const;
  std::optional<size_t> FrameIndex(int64_t frame_number) const;
  // The frame nearest to t, if one is within half a frame period (or 1 ms without a rate).
  std::optional<size_t> FrameAtTime(double seconds) const;
};

StatusOr<MarkerTrajectories> ParseTrc(std::string_view text);
StatusOr<MarkerTrajectories> ParseMarkerCsv(std::string_view text);
// "trc" when the text starts with "PathFileType", "csv" otherwise.
std::string_view MarkerFileFormat(std::string_view text);
// ParseTrc or ParseMarkerCsv, as MarkerFileFormat tells.
StatusOr<MarkerTrajectories> ParseMarkerFile(std::string_view text);

// OpenSim's TRC, tab-separated, in mm (missing markers as empty fields).
std::string WriteTrc(const MarkerTrajectories& markers, std::string_view file_name);

}  // namespace handkin
