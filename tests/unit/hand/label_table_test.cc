// Label tables as ITK-SNAP, 3D Slicer and FreeSurfer write them, the bone-name matcher that
// turns their names into the model's bones, and the label specification an upload carries.
#include "core/hand/label_table.h"

#include <gtest/gtest.h>

#include "core/hand/bone_names.h"

namespace handkin {
namespace {

// As ITK-SNAP 3.8 saves "Label Descriptions": its header, Clear Label, quoted names with
// blanks, visibility and mesh columns.
constexpr const char* kItkSnap = R"(################################################
# ITK-SnAP Label Description File
# File format:
# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL
# Fields:
#    IDX:   Zero-based index
#    -R-:   Red color component (0..255)
#    LABEL: Label description
################################################
    0     0    0    0        0  0  0    "Clear Label"
    1   255    0    0        1  1  1    "Metacarpal 1"
    2     0  255    0        1  1  1    "Proximal phalanx 1"
    3     0    0  255        1  1  1    "Distal phalanx 1"
    4   255  255    0        1  1  1    "R_MC2"
    5     0  255  255        1  1  1    "index proximal phalanx"
    6   255    0  255        1  1  1    "Index middle phalanx"
    7   255  239  213        1  1  1    "Index distal phalanx"
   25   205  133   63        1  1  1    "Scaphoid"
   26   210  180  140        1  0  0    "Distal radius"
)";

// 3D Slicer's colour table (.ctbl): names without blanks.
constexpr const char* kSlicer = R"(# Color table file /tmp/hand.ctbl
# 8 values
0 Background 0 0 0 0
11 Right_Metacarpal_III 128 174 128 255
12 Right_Prox_Phalanx_III 241 214 145 255
13 Right_Middle_Phalanx_III 177 122 101 255
14 Right_Distal_Phalanx_III 111 184 210 255
30 Right_Capitate 216 101 79 255
31 Skin 221 130 101 255
)";

// FreeSurfer-style lookup table: "#No. Label Name: R G B A" and names with dashes.
constexpr const char* kFreeSurfer = R"(#$Id: handLUT.txt $
#No. Label Name:                            R   G   B   A
0   Unknown                                 0   0   0   0
41  Left-Phalanx-proximalis-digiti-V        220 20  10  0
42  Left-Phalanx-media-digiti-V             220 20  10  0
43  Left-Phalanx-distalis-digiti-V          220 20  10  0
44  Left-Os-metacarpale-V                   220 20  10  0
45  Left-Sesamoid                           220 20  10  0
)";

TEST(LabelTable, ReadsAnItkSnapLabelDescriptionFile) {
  const LabelTable t = ParseLabelTable(kItkSnap).value();
  EXPECT_EQ(t.format, "itk-snap");
  ASSERT_EQ(t.entries.size(), 9u);  // Clear Label is the background
  EXPECT_EQ(t.entries[4].name, "index proximal phalanx");
  const LabelTableMatch m = MatchLabelTable(t).value();
  EXPECT_EQ(m.spec.mapping->ToString(), "MC1:1,PP1:2,PD1:3,MC2:4,PP2:5,PM2:6,PD2:7");
  EXPECT_FALSE(m.spec.other_background);
  EXPECT_EQ(m.spec.other_values, (std::vector<int64_t>{25, 26}));  // only the named ones
  EXPECT_EQ(m.spec.ToString(), "MC1:1,PP1:2,PD1:3,MC2:4,PP2:5,PM2:6,PD2:7;other=25,26");
  ASSERT_EQ(m.others.size(), 2u);
  EXPECT_EQ(m.others[0].value, 25);
  EXPECT_EQ(m.others[1].name, "Distal radius");
}

TEST(LabelTable, ReadsSlicerAndFreeSurferTables) {
  const LabelTable slicer = ParseLabelTable(kSlicer).value();
  EXPECT_EQ(slicer.format, "lookup-table");
  EXPECT_EQ(MatchLabelTable(slicer).value().spec.mapping->ToString(),
            "MC3:11,PP3:12,PM3:13,PD3:14");
  const LabelTableMatch fs = MatchLabelTable(ParseLabelTable(kFreeSurfer).value()).value();
  EXPECT_EQ(fs.spec.mapping->ToString(), "MC5:44,PP5:41,PM5:42,PD5:43");  // a left hand
  ASSERT_EQ(fs.others.size(), 1u);
  EXPECT_EQ(fs.others[0].name, "Left-Sesamoid");
}

TEST(LabelTable, TwoLabelsOfOneBoneOrAnAmbiguousNameAreRefused) {
  const auto twice = MatchLabelTable(ParseLabelTable("1 PP2\n2 Index_proximal_phalanx\n").value());
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().reason(), "label-table-ambiguous");
  EXPECT_NE(twice.status().message().find("PP2"), std::string::npos);
  for (const char* name : {"1 Metacarpal", "1 Middle_phalanx", "1 Phalanx_2_3",
                           "1 Thumb_middle_phalanx", "1 Proximal_distal_phalanx_2"}) {
    const auto r = MatchLabelTable(ParseLabelTable(name).value());
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_EQ(r.status().reason(), "label-table-ambiguous") << name;
  }
  EXPECT_EQ(MatchLabelTable(ParseLabelTable("1 Skin\n2 Radius\n").value()).status().reason(),
            "label-table-no-bones");
}

TEST(LabelTable, RefusesTextThatIsNoTable) {
  for (const std::string& bad :
       {std::string("PP2 5\n"), std::string("5\n"), std::string("1 PP2\n1 PP3\n"),
        std::string("-4 PP2\n"), std::string("99999999999 PP2\n"), std::string("# only\n"),
        std::string("1 \"PP2\n"), std::string("1 \"PP2\"\n2 PP3\n"),
        std::string("1 ") + std::string(300, 'x') + "\n",
        std::string(kMaxLabelTableBytes + 1, '#')}) {
    const auto t = ParseLabelTable(bad);
    ASSERT_FALSE(t.ok()) << bad.substr(0, 40);
    EXPECT_EQ(t.status().reason(), "label-table-invalid") << bad.substr(0, 40);
  }
  EXPECT_EQ(ParseLabelTable("\xEF\xBB\xBF"
                            "1 PP2\n")
                .value()
                .entries[0]
                .name,
            "PP2");  // a BOM
  EXPECT_EQ(ParseLabelTable("0 PP2\n1 PP3\n").status().reason(), "label-table-invalid");
  EXPECT_EQ(ParseLabelTable("65536 PP2\n").status().reason(), "label-table-invalid");
  std::string many;
  for (size_t v = 1; v <= kMaxLabelTableEntries + 1; ++v) many += std::to_string(v) + " x\n";
  EXPECT_EQ(ParseLabelTable(many).status().reason(), "label-table-invalid");
}

struct NameCase {
  const char* name;
  const char* bone;  // "" for no bone, "?" for ambiguous
};

// The matcher's table: how labs write the bones, and what must not become one.
TEST(BoneNames, MatchesTheWaysLabsNameBones) {
  const NameCase cases[] = {
      {"PP2", "PP2"},
      {"pp2", "PP2"},
      {"Proximal phalanx 2", "PP2"},
      {"index proximal phalanx", "PP2"},
      {"prox phalanx II", "PP2"},
      {"Phalanx proximalis digiti II", "PP2"},
      {"R_PP2", "PP2"},
      {"Left index proximal phalanx", "PP2"},
      {"PP2_right", "PP2"},
      {"1st metacarpal", "MC1"},
      {"Metacarpal_I", "MC1"},
      {"os metacarpale V", "MC5"},
      {"thumb distal phalanx", "PD1"},
      {"DP1", "PD1"},
      {"middle phalanx 3", "PM3"},
      {"middle finger proximal phalanx", "PP3"},
      {"middle phalanx of the middle finger", "PM3"},
      {"long finger metacarpal", "MC3"},
      {"ring finger intermediate phalanx", "PM4"},
      {"Phalanx media digiti IV", "PM4"},
      {"little finger distal phalanx", "PD5"},
      {"pinky_MC", "MC5"},
      {"Digit 5 ungual phalanx", "PD5"},
      {"D2 MP", "PM2"},
      {"Scaphoid", ""},
      {"Distal radius", ""},
      {"Ulna", ""},
      {"Thumb sesamoid", ""},
      {"Skin", ""},
      {"Extensor tendon 2", ""},
      {"Hamate", ""},
      {"Segment_1", ""},
      {"Metacarpal", "?"},
      {"middle phalanx", "?"},
      {"MCP2", ""},  // a joint, not a bone
      {"Thumb", "?"},
      {"Thumb middle phalanx", "?"},
      {"index ring proximal phalanx", "?"},
      // Slicer names without blanks, codes glued to Roman numerals, abbreviations.
      {"ProximalPhalanx2", "PP2"},
      {"DistalPhalanxIndex", "PD2"},
      {"MiddlePhalanxMiddle", "PM3"},
      {"IndexMC", "MC2"},
      {"MCII", "MC2"},
      {"DPI", "PD1"},
      {"Med phal 4", "PM4"},
      {"Phalanx proximalis pollicis", "PP1"},
      {"Middle phalanx of index finger", "PM2"},
      {"Trapezium", ""},
      {"Lunate", ""},
      // A part of a bone, a bone in words the matcher does not know: refused, never dropped.
      {"MC1 radial", "?"},
      {"Distal phalanx 2 nail", "?"},
      {"MC2 growth plate", "?"},
      {"Mittelhandknochen 2", "?"},
      {"Grundglied Zeigefinger", "?"},
      {"M\xc3\xa9tacarpien 1", "?"},
      {"P1 digit 2", "?"},
      {"Phalanx 1 finger 2", "?"},
  };
  for (const NameCase& c : cases) {
    const BoneNameMatch m = MatchBoneName(c.name);
    if (std::string(c.bone).empty()) {
      EXPECT_EQ(m.kind, BoneNameMatch::Kind::kNotABone) << c.name;
    } else if (std::string(c.bone) == "?") {
      EXPECT_EQ(m.kind, BoneNameMatch::Kind::kAmbiguous) << c.name;
      EXPECT_FALSE(m.why.empty()) << c.name;
    } else {
      ASSERT_EQ(m.kind, BoneNameMatch::Kind::kBone) << c.name << ": " << m.why;
      EXPECT_EQ(NameOf(*m.bone), c.bone) << c.name;
    }
  }
}

TEST(LabelSpec, TextRoundTripsAndRefusesOtherClauses) {
  for (const char* text : {"", "other=background", "MC1:7,PP1:8", "MC1:7,PP1:8;other=background",
                           "MC1:7;other=25,30"}) {
    const LabelSpec spec = LabelSpec::Parse(text).value();
    EXPECT_EQ(spec.ToString(), text);
  }
  EXPECT_FALSE(LabelSpec::Parse("other=refuse").value().other_background);
  EXPECT_TRUE(LabelSpec::Parse("other=refuse").value().IsDefault());
  EXPECT_EQ(LabelSpec::Parse("other=30, 25,30").value().ToString(), "other=25,30");
  for (const char* bad : {"other=yes", "MC1:1;MC2:2", "other=background;other=refuse", "XX:1",
                          "other=0", "other=70000", "other=1,,2"}) {
    const auto r = LabelSpec::Parse(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().reason(), "labels-mapping-invalid") << bad;
  }
}

}  // namespace
}  // namespace handkin
