#include "core/hand/label_mapping.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>

namespace handkin {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

Status MappingError(std::string message) {
  return InvalidArgumentError("labels-mapping-invalid", std::move(message));
}

// "25,26,30": positive values, sorted and made unique; at most 10,000.
StatusOr<std::vector<int64_t>> ParseValues(std::string_view text) {
  std::vector<int64_t> out;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string_view item = Trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    const std::optional<int64_t> v = ParseLabelValue(item);
    if (!v) {
      return MappingError(fmt::format("other value '{}' is not a label value (1-{})",
                                      item.substr(0, 32), kMaxLabelValue));
    }
    if (out.size() == 10000) return MappingError("more than 10,000 other values");
    out.push_back(*v);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

std::optional<int64_t> ParseLabelValue(std::string_view text) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || v <= 0 || v > kMaxLabelValue)
    return std::nullopt;
  return v;
}

LabelMapping LabelMapping::Default() {
  LabelMapping m;
  for (const auto& b : AllBones()) m.labels_[Index(b.bone)] = b.default_label;
  return m;
}

StatusOr<LabelMapping> LabelMapping::Parse(std::string_view text) {
  LabelMapping m;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string_view item = Trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    if (item.empty()) {
      if (comma == text.size()) break;
      return MappingError("empty entry in label mapping (expected BONE:VALUE,BONE:VALUE,...)");
    }
    const size_t colon = item.find(':');
    if (colon == std::string_view::npos) {
      return MappingError(fmt::format("label mapping entry '{}' is not BONE:VALUE", item));
    }
    const std::string_view name = Trim(item.substr(0, colon));
    const std::string_view value_text = Trim(item.substr(colon + 1));
    const auto bone = BoneFromName(name);
    if (!bone) {
      return MappingError(fmt::format(
          "label mapping names unknown bone '{}' (bones are MC1-MC5, PP1-PP5, PM2-PM5, PD1-PD5)",
          name));
    }
    const std::optional<int64_t> parsed = ParseLabelValue(value_text);
    if (!parsed) {
      return MappingError(fmt::format("label value '{}' for {} is not a label value (1-{})",
                                      value_text.substr(0, 32), NameOf(*bone), kMaxLabelValue));
    }
    const int64_t value = *parsed;
    if (m.Contains(*bone)) {
      return MappingError(fmt::format("label mapping gives {} twice", NameOf(*bone)));
    }
    if (auto other = m.BoneOf(value)) {
      return MappingError(fmt::format("label value {} is given to both {} and {}", value,
                                      NameOf(*other), NameOf(*bone)));
    }
    m.labels_[Index(*bone)] = value;
  }
  if (m.size() == 0) return MappingError("label mapping is empty");
  return m;
}

Status LabelMapping::Set(Bone bone, int64_t value) {
  if (value <= 0) {
    return MappingError(fmt::format("label value {} for {} must be positive", value, NameOf(bone)));
  }
  if (auto other = BoneOf(value); other && *other != bone) {
    return MappingError(fmt::format("label value {} already stands for {}", value, NameOf(*other)));
  }
  labels_[Index(bone)] = value;
  return Status::Ok();
}

std::optional<int64_t> LabelMapping::LabelOf(Bone bone) const {
  const int64_t v = labels_[Index(bone)];
  if (v == 0) return std::nullopt;
  return v;
}

std::optional<Bone> LabelMapping::BoneOf(int64_t value) const {
  if (value == 0) return std::nullopt;
  for (int i = 0; i < kBoneCount; ++i) {
    if (labels_[i] == value) return static_cast<Bone>(i);
  }
  return std::nullopt;
}

int LabelMapping::size() const {
  int n = 0;
  for (int64_t v : labels_) n += v != 0;
  return n;
}

std::string LabelMapping::ToString() const {
  std::string out;
  for (int i = 0; i < kBoneCount; ++i) {
    if (labels_[i] == 0) continue;
    if (!out.empty()) out += ',';
    out += fmt::format("{}:{}", NameOf(static_cast<Bone>(i)), labels_[i]);
  }
  return out;
}

StatusOr<LabelSpec> LabelSpec::Parse(std::string_view text) {
  LabelSpec spec;
  bool seen_other = false;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t semicolon = std::min(text.find(';', pos), text.size());
    const std::string_view clause = Trim(text.substr(pos, semicolon - pos));
    pos = semicolon + 1;
    if (clause.empty()) continue;
    if (clause.substr(0, 6) == "other=") {
      const std::string_view what = Trim(clause.substr(6));
      const auto refuse = [&] {
        return MappingError(
            fmt::format("'{}': give other=background (values that are no bone read as background), "
                        "other=refuse, or other=V,V,... (these values are other structures), once",
                        clause.substr(0, 64)));
      };
      if (seen_other) return refuse();
      seen_other = true;
      if (what == "background" || what == "refuse") {
        spec.other_background = what == "background";
        continue;
      }
      HANDKIN_ASSIGN_OR_RETURN(spec.other_values, ParseValues(what));
      if (spec.other_values.empty()) return refuse();
      continue;
    }
    if (clause.substr(0, 5) == "other") {
      return MappingError(fmt::format("'{}': write other=background, other=refuse or other=V,V,...",
                                      clause.substr(0, 64)));
    }
    if (spec.mapping) return MappingError("a label specification holds one mapping");
    HANDKIN_ASSIGN_OR_RETURN(spec.mapping, LabelMapping::Parse(clause));
  }
  // A value is a bone or another structure, not both.
  for (int64_t v : spec.other_values) {
    if (const auto bone = spec.mapping ? spec.mapping->BoneOf(v) : std::nullopt) {
      return MappingError(
          fmt::format("label value {} is both {} and another structure", v, NameOf(*bone)));
    }
  }
  return spec;
}

std::optional<std::string> LabelSpec::StoredText() const {
  if (IsDefault()) return std::nullopt;
  return ToString();
}

std::string LabelSpec::ToString() const {
  std::string out = mapping ? mapping->ToString() : "";
  std::string other;
  if (other_background) {
    other = "other=background";
  } else if (!other_values.empty()) {
    other = "other=";
    for (size_t i = 0; i < other_values.size(); ++i)
      other += (i ? "," : "") + std::to_string(other_values[i]);
  }
  if (!other.empty()) out += (out.empty() ? "" : ";") + other;
  return out;
}

}  // namespace handkin
