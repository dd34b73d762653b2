// Label tables as a client uploads them or --label-table reads them (ITK-SNAP, Slicer,
// FreeSurfer), the bone-name matcher on every name, and the label specification text of an
// upload's query. Whatever the bytes: no crash, no unbounded allocation, every refusal a
// 4xx problem; an accepted table is within its limits, its names valid UTF-8; a match maps
// each bone once and its specification reads back to itself.
#include <set>
#include <string>
#include <string_view>

#include "core/hand/bone_names.h"
#include "core/hand/label_table.h"
#include "core/util/utf8.h"
#include "tests/fuzz/fuzz_checks.h"

namespace {

using handkin::fuzz::Check;

void CheckSpec(std::string_view text) {
  const auto spec = handkin::LabelSpec::Parse(text);
  if (!spec.ok()) {
    handkin::fuzz::CheckRefusal(spec.status(), "LabelSpec::Parse");
    return;
  }
  const auto back = handkin::LabelSpec::Parse(spec->ToString());
  Check(back.ok() && *back == *spec, "a label specification reads back to itself");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = handkin::fuzz::AsText(data, size);
  CheckSpec(text.substr(0, 4096));
  const auto table = handkin::ParseLabelTable(text);
  if (!table.ok()) {
    handkin::fuzz::CheckRefusal(table.status(), "ParseLabelTable");
    return 0;
  }
  Check(!table->entries.empty() && table->entries.size() <= handkin::kMaxLabelTableEntries,
        "an accepted table has 1..kMaxLabelTableEntries labels");
  std::set<int64_t> values;
  for (const auto& e : table->entries) {
    Check(e.value > 0, "no entry is the background");
    Check(values.insert(e.value).second, "each value once");
    Check(!e.name.empty() && e.name.size() <= 4 * handkin::kMaxLabelNameBytes, "a name is bounded");
    Check(handkin::IsValidUtf8(e.name), "a name is valid UTF-8");
    const handkin::BoneNameMatch m = handkin::MatchBoneName(e.name);
    Check((m.kind == handkin::BoneNameMatch::Kind::kBone) == m.bone.has_value(),
          "a bone exactly when the name matched one");
  }
  const auto match = handkin::MatchLabelTable(*table);
  if (!match.ok()) {
    handkin::fuzz::CheckRefusal(match.status(), "MatchLabelTable");
    return 0;
  }
  Check(match->spec.mapping && match->spec.mapping->size() == static_cast<int>(match->bones.size()),
        "every matched bone is in the mapping, once");
  Check(match->bones.size() + match->others.size() == table->entries.size(),
        "every label is a bone or another structure");
  const auto back = handkin::LabelSpec::Parse(match->spec.ToString());
  Check(back.ok() && *back == match->spec, "the table's specification reads back to itself");
  return 0;
}
