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

// Lower case words and numbers: "R_Prox.Phalanx2" -> "r", "prox", "phalanx", "2"; CamelCase
// is split too ("ProximalPhalanx2", names without blanks as Slicer writes them), and a code
// glued to a Roman numeral ("MCII" -> "mc", "ii").
std::vector<std::string> Words(std::string_view name) {
  std::vector<std::string> out;
  std::string word;
  const auto flush = [&] {
    if (!word.empty()) out.push_back(word);
    word.clear();
  };
  char previous = ' ';
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalpha(u)) {
      const bool camel = std::isupper(u) && std::islower(static_cast<unsigned char>(previous));
      if (camel || (!word.empty() && std::isdigit(static_cast<unsigned char>(word.back()))))
        flush();
      word += static_cast<char>(std::tolower(u));
    } else if (std::isdigit(u)) {
      // "pp2", "mc1": a code and its number; "digit2", "d2": a finger marker and its number.
      if (!word.empty() && std::isalpha(static_cast<unsigned char>(word.back()))) flush();
      word += c;
    } else {
      flush();
    }
    previous = c;
  }
  flush();
  std::vector<std::string> split;
  for (const std::string& w : out) {
    static const char* kCodes[] = {"mc", "pp", "pm", "pd", "dp", "mp"};
    static const char* kRoman[] = {"i", "ii", "iii", "iv", "v"};
    bool done = false;
    for (const char* code : kCodes) {
      for (const char* roman : kRoman) {
        if (w == std::string(code) + roman) {
          split.push_back(code);
          split.push_back(roman);
          done = true;
        }
      }
    }
    if (!done) split.push_back(w);
  }
  return split;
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
  if (w == "mp" || w == "mid" || w == "med") return PhalanxKind::kMiddle;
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

// Words of structures that are not bones of the model: a name with one is another structure.
bool OtherStructure(const std::string& w) {
  static const std::set<std::string> kWords = {
      "carpal",   "carpals",    "carpus",    "scaphoid",  "lunate",      "triquetrum", "triquetral",
      "pisiform", "trapezium",  "trapezoid", "capitate",  "hamate",      "radius",     "ulna",
      "sesamoid", "sesamoids",  "skin",      "tendon",    "tendons",     "muscle",     "muscles",
      "nerve",    "vessel",     "vessels",   "artery",    "vein",        "cartilage",  "ligament",
      "fat",      "background", "clear",     "unknown",   "tissue",      "air",        "forearm",
      "wrist",    "hamatum",    "lunatum",   "capitatum", "scaphoideum", "hamulus",    "pisiforme"};
  return kWords.count(w) > 0;
}

// Words that qualify a part of a bone ("MC1 radial", "PD2 nail", "MC2 growth plate"): with a
// bone named, the name is not clearly the bone; without, another structure.
bool Qualifier(const std::string& w) {
  static const std::set<std::string> kWords = {"radial", "ulnar",     "plate",  "growth",
                                               "nail",   "epiphysis", "physis", "base",
                                               "head",   "shaft",     "tuft",   "cortex"};
  return kWords.count(w) > 0;
}

// Fragments of bone words in other spellings and languages (Mittelhandknochen, metacarpiano,
// falange, Grundglied, P1): a name with one that matched nothing is not clearly no bone.
bool LooksLikeABone(std::string_view name) {
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* f : {"carp", "mittelhand", "phal", "falang", "glied", "digit", "finger", "thumb",
                        "daumen", "pollic", "dedo", "doigt", "pouce"}) {
    if (lower.find(f) != std::string::npos) return true;
  }
  // P1, P2, P3 (phalanx numbering) next to a number or a finger.
  for (size_t i = 0; i + 1 < lower.size(); ++i) {
    if (lower[i] == 'p' && lower[i + 1] >= '1' && lower[i + 1] <= '3' &&
        (i == 0 || !std::isalpha(static_cast<unsigned char>(lower[i - 1]))))
      return true;
  }
  return false;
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
  std::string qualifier;      // a part of a bone
  for (size_t i = 0; i < words.size(); ++i) {
    const std::string& w = words[i];
    if (OtherStructure(w))
      return {BoneNameMatch::Kind::kNotABone, std::nullopt,
              fmt::format("'{}' is no bone of the model", w)};
    if (Qualifier(w)) {
      qualifier = w;
      continue;
    }
    if (w == "middle") {
      ++middles;
      continue;
    }
    if (w == "phalanx" || w == "phalange" || w == "phalanges" || w == "phal") {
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
  // A number alone ("Segment_1", "Label 12") names nothing - unless the name has the look of
  // a bone in words this matcher does not know: then it is not clearly no bone.
  if (kinds.empty() && !named_finger && !phalanx) {
    if (LooksLikeABone(name))
      return Ambiguous("looks like a bone name in words the matcher does not know");
    if (!qualifier.empty())
      return {BoneNameMatch::Kind::kNotABone, std::nullopt,
              fmt::format("'{}' without a bone", qualifier)};
    return {BoneNameMatch::Kind::kNotABone, std::nullopt, "names no bone kind and no finger"};
  }
  if (!qualifier.empty())
    return Ambiguous(fmt::format("'{}': a part of a bone, not clearly the whole bone", qualifier));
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
