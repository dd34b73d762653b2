#include "core/hand/bone_names.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <set>
#include <vector>

namespace handkin {
namespace {

enum class PhalanxKind { kMetacarpal, kProximal, kMiddle, kDistal };

// Lower case words and numbers: "R_Prox.Phalanx2" -> "r", "prox", "phalanx", "2".
std::vector<std::string> Words(std::string_view name) {
  std::vector<std::string> out;
  std::string word;
  const auto flush = [&] {
    if (!word.empty()) out.push_back(word);
    word.clear();
  };
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalpha(u)) {
      if (!word.empty() && std::isdigit(static_cast<unsigned char>(word.back()))) flush();
      word += static_cast<char>(std::tolower(u));
    } else if (std::isdigit(u)) {
      if (!word.empty() && std::isalpha(static_cast<unsigned char>(word.back()))) {
        // "pp2", "mc1", "dp3": a code; "digit2", "d2": a finger marker and its number. Split
        // either way; the code is recognised from its two parts.
        flush();
      }
      word += c;
    } else {
      flush();
    }
  }
  flush();
  return out;
}

std::optional<PhalanxKind> KindWord(const std::string& w) {
  static const std::array<std::pair<const char*, PhalanxKind>, 18> kWords = {{
      {"metacarpal", PhalanxKind::kMetacarpal},
      {"metacarpale", PhalanxKind::kMetacarpal},
      {"metacarpus", PhalanxKind::kMetacarpal},
      {"metacarpi", PhalanxKind::kMetacarpal},
      {"metacarpals", PhalanxKind::kMetacarpal},
      {"mc", PhalanxKind::kMetacarpal},
      {"proximal", PhalanxKind::kProximal},
      {"proximalis", PhalanxKind::kProximal},
      {"prox", PhalanxKind::kProximal},
      {"pp", PhalanxKind::kProximal},
      {"media", PhalanxKind::kMiddle},
      {"intermediate", PhalanxKind::kMiddle},
      {"intermedia", PhalanxKind::kMiddle},
      {"pm", PhalanxKind::kMiddle},
      {"distal", PhalanxKind::kDistal},
      {"distalis", PhalanxKind::kDistal},
      {"dist", PhalanxKind::kDistal},
      {"ungual", PhalanxKind::kDistal},
  }};
  for (const auto& [word, kind] : kWords)
    if (w == word) return kind;
  if (w == "mp" || w == "mid") return PhalanxKind::kMiddle;
  if (w == "pd" || w == "dp") return PhalanxKind::kDistal;
  return std::nullopt;
}

std::optional<int> FingerWord(const std::string& w) {
  static const std::array<std::pair<const char*, int>, 36> kWords = {{
      {"1", 1},        {"i", 1},         {"first", 1},   {"1st", 1},    {"thumb", 1},
      {"pollex", 1},   {"pollicis", 1},  {"2", 2},       {"ii", 2},     {"second", 2},
      {"2nd", 2},      {"index", 2},     {"indicis", 2}, {"3", 3},      {"iii", 3},
      {"third", 3},    {"3rd", 3},       {"long", 3},    {"medius", 3}, {"medii", 3},
      {"4", 4},        {"iv", 4},        {"fourth", 4},  {"4th", 4},    {"ring", 4},
      {"anularis", 4}, {"annularis", 4}, {"5", 5},       {"v", 5},      {"fifth", 5},
      {"5th", 5},      {"little", 5},    {"small", 5},   {"pinky", 5},  {"pinkie", 5},
      {"minimus", 5},
  }};
  for (const auto& [word, finger] : kWords)
    if (w == word) return finger;
  if (w == "minimi") return 5;
  return std::nullopt;
}

// Words of structures that are not bones of the model.
bool OtherStructure(const std::string& w) {
  static const std::set<std::string> kWords = {
      "carpal",    "carpals",   "carpus",    "scaphoid",   "lunate",  "triquetrum", "triquetral",
      "pisiform",  "trapezium", "trapezoid", "capitate",   "hamate",  "radius",     "ulna",
      "radial",    "ulnar",     "sesamoid",  "sesamoids",  "skin",    "tendon",     "tendons",
      "muscle",    "muscles",   "nerve",     "vessel",     "vessels", "artery",     "vein",
      "cartilage", "ligament",  "fat",       "background", "clear",   "unknown",    "tissue",
      "air",       "nail",      "plate",     "epiphysis",  "physis",  "forearm",    "wrist"};
  return kWords.count(w) > 0;
}

BoneNameMatch Ambiguous(std::string why) {
  return {BoneNameMatch::Kind::kAmbiguous, std::nullopt, std::move(why)};
}

}  // namespace

BoneNameMatch MatchBoneName(std::string_view name) {
  const std::vector<std::string> words = Words(name);
  std::set<PhalanxKind> kinds;
  std::set<int> fingers;
  int middles = 0;            // "middle": a kind or a finger, decided below
  bool named_finger = false;  // by a word (thumb, index, ...), not only a number
  bool phalanx = false;       // "phalanx" without saying which
  for (size_t i = 0; i < words.size(); ++i) {
    const std::string& w = words[i];
    if (OtherStructure(w))
      return {BoneNameMatch::Kind::kNotABone, std::nullopt,
              fmt::format("'{}' is no bone of the model", w)};
    if (w == "middle") {
      ++middles;
      continue;
    }
    if (w == "phalanx" || w == "phalange" || w == "phalanges") {
      phalanx = true;
      continue;
    }
    if (const auto k = KindWord(w)) {
      kinds.insert(*k);
      continue;
    }
    if (const auto f = FingerWord(w)) {
      fingers.insert(*f);
      named_finger |= !std::isdigit(static_cast<unsigned char>(w[0]));
      continue;
    }
    // Anything else (phalanx, digit, bone, left, a lab's prefix) neither helps nor hurts.
  }
  // "middle": the finger if another kind is named, the phalanx if a finger is; both when
  // said twice ("middle phalanx of the middle finger").
  if (middles >= 2) {
    kinds.insert(PhalanxKind::kMiddle);
    fingers.insert(3);
  } else if (middles == 1) {
    if (!kinds.empty()) {
      fingers.insert(3);
    } else if (!fingers.empty()) {
      kinds.insert(PhalanxKind::kMiddle);
    } else {
      return Ambiguous("'middle' without a finger or another bone kind: which bone?");
    }
  }
  // A number alone ("Segment_1", "Label 12") names nothing.
  if (kinds.empty() && !named_finger && !phalanx)
    return {BoneNameMatch::Kind::kNotABone, std::nullopt, "names no bone kind and no finger"};
  if (kinds.size() != 1) {
    return Ambiguous(kinds.empty() ? "names a finger but no bone kind (metacarpal, proximal, "
                                     "middle or distal phalanx)"
                                   : "names more than one bone kind");
  }
  if (fingers.size() != 1) {
    return Ambiguous(fingers.empty() ? "names a bone kind but no finger (1-5, thumb ... little)"
                                     : "names more than one finger");
  }
  static constexpr const char* kCodes[] = {"MC", "PP", "PM", "PD"};
  const std::string code =
      fmt::format("{}{}", kCodes[static_cast<int>(*kinds.begin())], *fingers.begin());
  const std::optional<Bone> bone = BoneFromName(code);
  if (!bone) return Ambiguous(fmt::format("would be {}, which the hand model does not have", code));
  return {BoneNameMatch::Kind::kBone, bone, ""};
}

}  // namespace handkin
