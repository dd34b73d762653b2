// Label tables as labs keep them beside their label maps, read and matched to the model's
// bones, so a mapping is read rather than typed:
//
//   ITK-SNAP label description   IDX -R- -G- -B- -A-- VIS MSH "LABEL"  (quoted label)
//   3D Slicer colour table       value name r g b a   (.ctbl / .txt; names without blanks)
//   FreeSurfer lookup table      value name r g b [a] (FreeSurferColorLUT.txt style)
//
// Lines that are blank or start with '#' are comments. Value 0 is the background. Every other
// entry's name goes through MatchBoneName (core/hand/bone_names.h): the bones become the
// mapping, the entries that name no bone are other structures (those values, and only those,
// read as background), and an
// entry whose name is ambiguous, or two entries naming one bone, make the table refused - the
// caller shows every match back before it is used.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/hand/label_mapping.h"
#include "core/util/status.h"

namespace handkin {

struct LabelTableEntry {
  int64_t value = 0;
  std::string name;
};

struct LabelTable {
  std::string format;                    // "itk-snap" or "lookup-table" (Slicer, FreeSurfer)
  std::vector<LabelTableEntry> entries;  // value 0 left out, in file order
};

// Limits before anything is allocated from the text.
inline constexpr size_t kMaxLabelTableBytes = size_t{1} << 20;
inline constexpr size_t kMaxLabelTableEntries = 10000;
inline constexpr size_t kMaxLabelNameBytes = 256;

// kInvalidArgument "label-table-invalid" (with the line number) for text that is no such
// table: too large, a line without a value and a name, a value given twice or out of range.
StatusOr<LabelTable> ParseLabelTable(std::string_view text);
// The same from a file, of which at most kMaxLabelTableBytes + 1 bytes are read (more is
// refused by ParseLabelTable). kNotFound "label-table-unreadable" when it cannot be opened.
StatusOr<LabelTable> ReadLabelTable(const std::string& path);

struct LabelTableMatch {
  struct Bone {
    int64_t value;
    std::string name;
    handkin::Bone bone;
  };
  struct Other {
    int64_t value;
    std::string name;
    std::string why;
  };
  std::vector<Bone> bones;    // in bone order
  std::vector<Other> others;  // in file order
  LabelSpec spec;             // the bones' mapping; the others' values read as background
};

// kInvalidArgument "label-table-ambiguous" for an entry whose name is ambiguous or two
// entries of one bone (both named in the message), "label-table-no-bones" when no entry
// names a bone.
StatusOr<LabelTableMatch> MatchLabelTable(const LabelTable& table);

}  // namespace handkin
