#include "tests/bench/bench_settings.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

namespace handkin::bench {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string Machine() {
  const unsigned cores = std::thread::hardware_concurrency();
  std::string model = "unknown CPU";
  if (FILE* f = std::fopen("/proc/cpuinfo", "r")) {
    char line[512];
    while (std::fgets(line, sizeof line, f)) {
      if (std::string(line).rfind("model name", 0) == 0) {
        model = std::string(line).substr(std::string(line).find(':') + 2);
        model.erase(model.find_last_not_of(" \n") + 1);
        break;
      }
    }
    std::fclose(f);
  }
  return fmt::format("{} cores, {}", cores, model);
}

void ForEachSetting(const char* variable,
                    const std::function<void(const std::string&, double)>& f) {
  const char* set = std::getenv(variable);
  if (!set) return;
  const std::string text = set;
  for (size_t pos = 0; pos < text.size();) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const size_t eq = item.find('=');
    // A value that is not a number whole is NaN, which ApplySettings refuses.
    double value = std::nan("");
    if (eq != std::string::npos) {
      const std::string text_value = item.substr(eq + 1);
      char* end = nullptr;
      const double v = std::strtod(text_value.c_str(), &end);
      if (!text_value.empty() && *end == '\0') value = v;
    }
    f(item.substr(0, eq), value);
    pos = comma + 1;
  }
}

bool ApplySettings(const char* variable, const SettingTable& table) {
  std::string unknown;
  std::vector<std::pair<const std::function<void(double)>*, double>> known;
  std::string not_numbers;
  ForEachSetting(variable, [&](const std::string& k, double v) {
    if (const auto it = table.find(k); it == table.end())
      unknown += " " + k;
    else if (std::isnan(v))
      not_numbers += " " + k;
    else
      known.emplace_back(&it->second, v);
  });
  if (!unknown.empty() || !not_numbers.empty()) {
    if (!unknown.empty())
      std::fprintf(stderr, "%s: unknown setting(s)%s\n", variable, unknown.c_str());
    if (!not_numbers.empty())
      std::fprintf(stderr, "%s: not a number:%s\n", variable, not_numbers.c_str());
    return false;
  }
  for (const auto& [set, v] : known) (*set)(v);
  return true;
}

void ApplyPhantomSettings(PhantomOptions& p) {
  ForEachSetting("HANDKIN_BENCH_PHANTOM", [&](const std::string& k, double v) {
    if (k == "jitter") p.scan.boundary_jitter_mm = v;
    if (k == "slice") p.scan.slice_jitter_mm = v;
    if (k == "threshold") p.scan.threshold_spread_mm = v;
    if (k == "slab") p.scan.missing_slab_probability = v;
    if (k == "banding") p.scan.banding_depth = v;
    if (k == "noise") p.scan.noise_sigma = v;
    if (k == "tilt") p.scan.max_tilt_deg = v;
    if (k == "voxel") p.scan.voxel_mm.setConstant(v);
    if (k == "acq") p.scan.acquisition_voxel_mm.setConstant(v);
    if (k == "seed") p.seed = static_cast<uint64_t>(v);
    if (k == "voxel_z") p.scan.voxel_mm.z() = v;  // after voxel=: anisotropic grids
    if (k == "acq_z") p.scan.acquisition_voxel_mm.z() = v;
    if (k == "offset") p.scan.segmentation_offset_mm = v;
    if (k == "scale") p.model.bone_scale.fill(v);  // a smaller or larger hand
    if (const auto bone = BoneFromName(k)) p.model.bone_scale[Index(*bone)] = v;  // PD5=0.7
  });
}

}  // namespace handkin::bench
