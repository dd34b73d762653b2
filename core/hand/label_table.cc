#include "core/hand/label_table.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <map>

#include "core/hand/bone_names.h"
#include "core/hand/label_mapping.h"
#include "core/util/utf8.h"

namespace handkin {
namespace {

Status TableError(size_t line, std::string why) {
  return InvalidArgumentError("label-table-invalid",
                              fmt::format("label table line {}: {}", line, why));
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// The first blank-separated word of `s`, removed from it.
std::string_view NextWord(std::string_view& s) {
  s = Trim(s);
  const size_t end = std::min(s.find_first_of(" \t"), s.size());
  const std::string_view word = s.substr(0, end);
  s.remove_prefix(end);
  return word;
}

// One line's entry; `line` counts from 1, for messages.
StatusOr<LabelTableEntry> ParseLine(std::string_view text, size_t line, std::string* format) {
  std::string_view rest = text;
  const std::string_view first = NextWord(rest);
  LabelTableEntry e;
  const auto [end, ec] = std::from_chars(first.data(), first.data() + first.size(), e.value);
  if (ec != std::errc() || end != first.data() + first.size())
    return TableError(line, fmt::format("'{}' is no label value", ValidUtf8(first.substr(0, 32))));
  if (e.value < 0 || e.value > kMaxLabelValue)
    return TableError(line, fmt::format("label value {} is out of range", e.value));
  const size_t open = rest.find('"');
  if (open != std::string_view::npos) {
    // ITK-SNAP: the label is the quoted text at the end of the line.
    const size_t close = rest.rfind('"');
    if (close == open) return TableError(line, "a quoted label without its closing quote");
    e.name = std::string(rest.substr(open + 1, close - open - 1));
    *format = "itk-snap";
  } else {
    e.name = std::string(NextWord(rest));
    *format = "lookup-table";
  }
  if (e.name.empty()) return TableError(line, fmt::format("label value {} has no name", e.value));
  if (e.name.size() > kMaxLabelNameBytes)
    return TableError(line, fmt::format("a name longer than {} bytes", kMaxLabelNameBytes));
  e.name = ValidUtf8(e.name);
  return e;
}

}  // namespace

StatusOr<LabelTable> ParseLabelTable(std::string_view text) {
  if (text.size() > kMaxLabelTableBytes) {
    return InvalidArgumentError(
        "label-table-invalid",
        fmt::format("a label table is at most {} bytes", kMaxLabelTableBytes));
  }
  LabelTable table;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark
  std::map<int64_t, size_t> line_of;  // value -> the line that named it
  size_t line = 0, pos = 0;
  while (pos < text.size()) {
    const size_t eol = std::min(text.find('\n', pos), text.size());
    const std::string_view raw = Trim(text.substr(pos, eol - pos));
    pos = eol + 1;
    ++line;
    if (raw.empty() || raw.front() == '#') continue;
    std::string format;  // this line's
    HANDKIN_ASSIGN_OR_RETURN(LabelTableEntry e, ParseLine(raw, line, &format));
    if (!table.format.empty() && format != table.format)
      return TableError(line, "quoted and unquoted labels mixed: one table format per file");
    table.format = format;
    if (const auto [it, fresh] = line_of.emplace(e.value, line); !fresh)
      return TableError(line,
                        fmt::format("value {} is named on line {} already", e.value, it->second));
    if (e.value == 0) {  // the background; naming a bone there is a mistake, not a choice
      if (MatchBoneName(e.name).kind == BoneNameMatch::Kind::kBone)
        return TableError(line, fmt::format("value 0 is the background, not '{}'", e.name));
      continue;
    }
    if (table.entries.size() == kMaxLabelTableEntries)
      return TableError(line, fmt::format("more than {} labels", kMaxLabelTableEntries));
    table.entries.push_back(std::move(e));
  }
  if (table.entries.empty())
    return InvalidArgumentError("label-table-invalid", "the label table names no label");
  return table;
}

StatusOr<LabelTable> ReadLabelTable(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return NotFoundError("label-table-unreadable", fmt::format("cannot open {}", path));
  std::string text(kMaxLabelTableBytes + 1, '\0');
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(f.gcount()));
  return ParseLabelTable(text);
}

StatusOr<LabelTableMatch> MatchLabelTable(const LabelTable& table) {
  LabelTableMatch out;
  std::map<Bone, const LabelTableEntry*> by_bone;
  for (const LabelTableEntry& e : table.entries) {
    const BoneNameMatch m = MatchBoneName(e.name);
    if (m.kind == BoneNameMatch::Kind::kAmbiguous) {
      return InvalidArgumentError(
          "label-table-ambiguous",
          fmt::format("label {} '{}' {}; rename it, or give the mapping (labels=PP2:{},...)",
                      e.value, e.name, m.why, e.value));
    }
    if (m.kind == BoneNameMatch::Kind::kNotABone) {
      out.others.push_back({e.value, e.name, m.why});
      continue;
    }
    if (const auto [it, fresh] = by_bone.emplace(*m.bone, &e); !fresh) {
      return InvalidArgumentError(
          "label-table-ambiguous",
          fmt::format("labels {} '{}' and {} '{}' both name {}", it->second->value,
                      it->second->name, e.value, e.name, NameOf(*m.bone)));
    }
  }
  if (by_bone.empty()) {
    return InvalidArgumentError("label-table-no-bones",
                                "no label of the table names a bone of the hand model");
  }
  LabelMapping mapping;
  for (const auto& [bone, e] : by_bone) {  // bone order
    HANDKIN_RETURN_IF_ERROR(mapping.Set(bone, e->value));
    out.bones.push_back({e->value, e->name, bone});
  }
  out.spec.mapping = mapping;
  // The table names them: those values are other structures on purpose, and only those (a
  // value the table does not name may be a bone it forgot).
  for (const auto& o : out.others) out.spec.other_values.push_back(o.value);
  std::sort(out.spec.other_values.begin(), out.spec.other_values.end());
  return out;
}

}  // namespace handkin
