// Which label value in a label map stands for which bone.
//
// The default is docs/design.md's (MC1=1, PP1=2, ..., PD5=19; 0 background). An upload may give
// its own mapping as "MC1:1,PP1:2,..."; it replaces the default entirely, so a bone it does
// not name is not expected in the volume.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/hand/topology.h"
#include "core/util/status.h"

namespace handkin {

// The largest value a label map holds: its voxels are read as uint16 at most.
inline constexpr int64_t kMaxLabelValue = 65535;

// "104" -> 104; nullopt unless the whole text is a decimal integer in 1..kMaxLabelValue.
std::optional<int64_t> ParseLabelValue(std::string_view text);

class LabelMapping {
 public:
  // No bone mapped.
  LabelMapping() = default;

  static LabelMapping Default();
  // "MC1:1, PP1:2". Errors (reason "labels-mapping-invalid"): unknown bone, a bone or a
  // value given twice, a value that is not a positive integer, an empty mapping.
  static StatusOr<LabelMapping> Parse(std::string_view text);

  // Maps bone to value (> 0), replacing any earlier value for that bone.
  Status Set(Bone bone, int64_t value);

  std::optional<int64_t> LabelOf(Bone bone) const;
  std::optional<Bone> BoneOf(int64_t value) const;
  bool Contains(Bone bone) const { return labels_[Index(bone)] != 0; }
  int size() const;

  // "MC1:1,PP1:2,..." in bone order; Parse(ToString()) round-trips.
  std::string ToString() const;

  friend bool operator==(const LabelMapping&, const LabelMapping&) = default;

 private:
  std::array<int64_t, kBoneCount> labels_{};  // 0: not mapped
};

// What an upload says about its label values: the mapping (none: the default, or a
// .seg.nrrd's segment names) and what becomes of values no bone is mapped to - refused
// (the default: a typo in a mapping must not silently drop a bone), or read as background
// because the map holds other structures on purpose (carpals, forearm bones, skin).
//
// Text, as the service stores it with a posture: "MC1:1,PP1:2,...", "other=background", or
// both joined by ';' ("MC1:1,PP1:2;other=background"). A label table names its other
// structures: "other=25,26" makes exactly those values background (at most 10,000). The
// empty text is the default.
struct LabelSpec {
  std::optional<LabelMapping> mapping;
  bool other_background = false;      // every value no bone is mapped to
  std::vector<int64_t> other_values;  // these values (sorted, unique), if not all

  // kInvalidArgument "labels-mapping-invalid" for a mapping LabelMapping::Parse refuses or a
  // clause that is neither a mapping nor other=background|refuse.
  static StatusOr<LabelSpec> Parse(std::string_view text);
  // Parse(ToString()) round-trips; "" for the default.
  std::string ToString() const;
  // As the service stores it: nullopt for the default, else ToString().
  std::optional<std::string> StoredText() const;
  bool IsDefault() const { return !mapping && !other_background && other_values.empty(); }

  friend bool operator==(const LabelSpec&, const LabelSpec&) = default;
};

}  // namespace handkin
