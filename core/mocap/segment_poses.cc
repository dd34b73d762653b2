#include "core/mocap/segment_poses.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/geometry/absolute_orientation.h"
#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"

namespace handkin {
namespace {

bool IsPalm(Bone b) {
  return b == Bone::kMC3 || b == Bone::kMC4 || b == Bone::kMC5;
}

// Registration's sigmas have no counterpart here; the fit residual stands in, with floors so
// that eq. 12's weights stay finite for noise-free markers.
constexpr double kMinSigmaT = 0.01;               // mm
constexpr double kMinSigmaR = 0.01 * M_PI / 180;  // rad

std::vector<std::string> SplitNames(std::string_view text) {
  std::vector<std::string> out;
  while (!text.empty()) {
    const size_t comma = text.find(',');
    std::string_view name = text.substr(0, comma);
    while (!name.empty() && name.front() == ' ') name.remove_prefix(1);
    while (!name.empty() && name.back() == ' ') name.remove_suffix(1);
    out.emplace_back(name);
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return out;
}

RigidTransform TripleFrame(const std::vector<Eigen::Vector3d>& x) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : x) c += p;
  c /= static_cast<double>(x.size());
  const Eigen::Vector3d ex = (x[1] - x[0]).normalized();
  const Eigen::Vector3d ez = ex.cross(x[2] - x[0]).normalized();
  Eigen::Matrix3d r;
  r << ex, ez.cross(ex), ez;
  return {r, c};
}

// The index of the frame a choice names, or kInvalidArgument "mocap-frames-invalid".
StatusOr<size_t> ResolveFrame(const MarkerTrajectories& m, const FrameChoice& choice) {
  if (choice.frame) {
    if (const auto i = m.FrameIndex(*choice.frame)) return *i;
    return InvalidArgumentError("mocap-frames-invalid",
                                fmt::format("no frame {} in the recording ({}..{})", *choice.frame,
                                            m.frames.front(), m.frames.back()));
  }
  if (choice.time) {
    if (const auto i = m.FrameAtTime(*choice.time)) return *i;
    return InvalidArgumentError("mocap-frames-invalid",
                                fmt::format("no frame at {} s in the recording", *choice.time));
  }
  return size_t{0};
}

}  // namespace

MarkerSet MarkerSet::Default() {
  MarkerSet m;
  for (const BoneInfo& b : AllBones()) {
    const std::string segment = IsPalm(b.bone) ? "PALM" : std::string(b.name);
    for (int k = 1; k <= 3; ++k)
      m.markers[Index(b.bone)].push_back(fmt::format("{}_{}", segment, k));
  }
  return m;
}

StatusOr<MarkerSet> MarkerSet::Parse(std::string_view text, MarkerSet base) {
  while (!text.empty()) {
    const size_t semi = text.find(';');
    const std::string_view item = text.substr(0, semi);
    text.remove_prefix(semi == std::string_view::npos ? text.size() : semi + 1);
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    const auto invalid = [&](std::string_view why) {
      return InvalidArgumentError("markers-invalid", fmt::format("'{}': {}", item, why));
    };
    if (eq == std::string_view::npos) return invalid("expected SEGMENT=m1,m2,m3");
    const std::string segment(item.substr(0, eq));
    const std::vector<std::string> names = SplitNames(item.substr(eq + 1));
    if (names.size() < 3) return invalid("a segment needs three or more markers");
    for (const std::string& n : names)
      if (n.empty()) return invalid("empty marker name");
    if (segment == "PALM" || segment == "palm") {
      for (Bone b : {Bone::kMC3, Bone::kMC4, Bone::kMC5}) base.markers[Index(b)] = names;
      continue;
    }
    const auto bone = BoneFromName(segment);
    if (!bone) return invalid("unknown segment (a bone name or PALM)");
    if (IsPalm(*bone)) return invalid("MC3-MC5 are the palm segment: name it PALM");
    base.markers[Index(*bone)] = names;
  }
  return base;
}

StatusOr<SegmentPoses> ComputeSegmentPoses(const MarkerTrajectories& m,
                                           const SegmentPoseOptions& options) {
  HANDKIN_ASSIGN_OR_RETURN(const size_t ref, ResolveFrame(m, options.reference));
  std::vector<size_t> targets;
  if (options.postures.empty()) {
    for (size_t f = 0; f < m.frames.size(); ++f)
      if (f != ref) targets.push_back(f);
  } else {
    for (const FrameChoice& c : options.postures) {
      HANDKIN_ASSIGN_OR_RETURN(const size_t f, ResolveFrame(m, c));
      if (f == ref) {
        return InvalidArgumentError("mocap-frames-invalid",
                                    fmt::format("frame {} is the reference", m.frames[f]));
      }
      targets.push_back(f);
    }
  }
  if (targets.empty())
    return InvalidArgumentError("mocap-frames-invalid", "no posture frames besides the reference");

  SegmentPoses out;
  out.postures = static_cast<int>(targets.size());
  out.reference_frame = m.frames[ref];
  const auto markers_at = [&](size_t frame, const std::vector<size_t>& idx,
                              std::vector<Eigen::Vector3d>& x) {
    x.clear();
    for (size_t i : idx) {
      if (!m.positions[frame][i].allFinite()) return false;
      x.push_back(m.positions[frame][i]);
    }
    return true;
  };
  for (const BoneInfo& b : AllBones()) {
    const std::vector<std::string>& names = options.markers.markers[Index(b.bone)];
    std::vector<size_t> idx;
    for (const std::string& n : names) {
      if (const auto i = m.MarkerIndex(n)) idx.push_back(*i);
    }
    if (names.empty() || idx.size() != names.size()) continue;  // segment not recorded
    std::vector<Eigen::Vector3d> x0, x;
    if (!markers_at(ref, idx, x0)) {
      out.skipped.push_back(fmt::format("{}: markers missing in the reference frame", b.name));
      continue;
    }
    const RigidTransform frame = TripleFrame(x0);
    if (!IsPalm(b.bone) || b.bone == Bone::kMC4) out.segments.push_back({b.bone, frame});
    double spread = 0;
    for (const auto& p : x0) spread += (p - frame.translation).squaredNorm();
    spread = std::sqrt(spread / static_cast<double>(x0.size()));
    for (size_t f : targets) {
      const std::string posture = fmt::format("f{}", m.frames[f]);
      if (!markers_at(f, idx, x)) {
        out.skipped.push_back(fmt::format("{} {}: markers missing", posture, b.name));
        continue;
      }
      const auto motion = AlignPoints(x0, x);
      if (!motion) {
        out.skipped.push_back(fmt::format("{} {}: markers collinear", posture, b.name));
        continue;
      }
      double rss = 0;
      for (size_t k = 0; k < x.size(); ++k) rss += (*motion * x0[k] - x[k]).squaredNorm();
      BonePose pose;
      pose.motion = *motion;
      pose.centroid = frame.translation;
      pose.sigma_t = std::max(kMinSigmaT, std::sqrt(rss / static_cast<double>(x.size())));
      pose.sigma_r = std::max(kMinSigmaR, pose.sigma_t / std::max(spread, 1.0));
      out.poses.Add(posture, b.bone, pose);
    }
  }
  if (out.segments.empty()) {
    return InvalidArgumentError(
        "markers-missing",
        "no segment has its markers in the recording (default names PP2_1..PP2_3, PALM_1..3; "
        "override with markers=PP2=a,b,c;...)");
  }
  return out;
}

}  // namespace handkin
