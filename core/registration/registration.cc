#include "core/registration/registration.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>

#include "core/geometry/rotation.h"
#include "core/geometry/rotation_mean.h"
#include "core/registration/point_distance_grid.h"
#include "core/util/random.h"

namespace handkin {
namespace {

uint64_t BoneSeed(const RegistrationOptions& o, const std::string& posture, Bone bone) {
  return MixSeed(MixSeed(o.seed, std::hash<std::string>{}(posture)),
                 static_cast<uint64_t>(Index(bone)));
}

struct Repeat {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d displacement;
  Eigen::Quaterniond q;
};

// Greedy clustering of the repeats' rotations: the estimate with the most unassigned
// neighbours within the threshold and those neighbours form a cluster, until none is left.
std::vector<std::vector<int>> ClusterRotations(const std::vector<Repeat>& repeats,
                                               double threshold) {
  const int n = static_cast<int>(repeats.size());
  const double cos_half = std::cos(0.5 * threshold);
  std::vector<std::vector<uint8_t>> near(n, std::vector<uint8_t>(n, 0));
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) {
      near[i][j] = near[j][i] = std::abs(repeats[i].q.dot(repeats[j].q)) >= cos_half;
    }
  }
  std::vector<uint8_t> assigned(n, 0);
  std::vector<std::vector<int>> clusters;
  for (;;) {
    int best = -1, best_count = 0;
    for (int i = 0; i < n; ++i) {
      if (assigned[i]) continue;
      int count = 0;
      for (int j = 0; j < n; ++j) count += !assigned[j] && near[i][j];
      if (count > best_count) {
        best = i;
        best_count = count;
      }
    }
    if (best < 0) break;
    std::vector<int> members;
    for (int j = 0; j < n; ++j) {
      if (!assigned[j] && near[best][j]) {
        members.push_back(j);
        assigned[j] = 1;
      }
    }
    clusters.push_back(std::move(members));
  }
  return clusters;
}

// Eqs. 3-6 over a cluster's members.
PoseCluster Summarise(const std::vector<Repeat>& repeats, const std::vector<int>& members) {
  PoseCluster c;
  c.size = static_cast<int>(members.size());
  std::vector<Eigen::Matrix3d> rs;
  for (int k : members) {
    rs.push_back(repeats[k].rotation);
    c.displacement += repeats[k].displacement / static_cast<double>(c.size);
  }
  c.rotation = MeanRotation(rs).rotation;
  double sum_r2 = 0, sum_t2 = 0;
  for (int k : members) {
    sum_r2 += std::pow(AngDist(c.rotation, repeats[k].rotation), 2);
    sum_t2 += (c.displacement - repeats[k].displacement).squaredNorm();
  }
  const double n = c.size;
  c.spread_r = std::sqrt(sum_r2 / n);
  c.sigma_r = n > 1 ? std::sqrt(sum_r2 / (n * (n - 1))) : 0.0;
  c.sigma_t = n > 1 ? std::sqrt(sum_t2 / (n * (n - 1))) : 0.0;
  return c;
}

bool Contains(const std::vector<std::string>& list, std::string_view item) {
  return std::find(list.begin(), list.end(), item) != list.end();
}

void UpdateStatus(BonePoseEstimate& e) {
  if (e.status == PoseStatus::kDiscarded) return;
  e.status = e.flags.empty() ? PoseStatus::kOk : PoseStatus::kFlagged;
}

// Takes cluster k as the result and refines it.
void Choose(BonePoseEstimate& e, int k, const ReferenceBone& reference, const IcpTarget* target,
            const RegistrationOptions& o) {
  e.chosen_cluster = k;
  const PoseCluster& c = e.clusters[k];
  e.sigma_r = c.sigma_r;
  e.sigma_t = c.sigma_t;
  e.clustered_motion =
      RigidTransform::FromCentroidDisplacement(c.rotation, c.displacement, e.centroid);
  e.motion = e.clustered_motion;
  e.refined = false;
  e.refinement.reset();
  if (c.size < o.min_cluster_size) {
    e.status = PoseStatus::kDiscarded;
    AddFlag(e, "cluster-too-small");
    return;
  }
  if (!o.refine || !target) return;
  e.refinement = target->Refine(reference.points.points, e.clustered_motion, o.icp);
  const double moved_deg =
      RadToDeg(AngDist(e.refinement->motion.rotation, e.clustered_motion.rotation));
  const double moved_mm = (e.refinement->motion.CentroidDisplacement(e.centroid) -
                           e.clustered_motion.CentroidDisplacement(e.centroid))
                              .norm();
  // The refinement is taken when it fits better; if it had to travel far, the clusters were
  // off and a person should look.
  if (e.refinement->pairs > 0 && e.refinement->rms_mm <= e.refinement->initial_rms_mm) {
    e.motion = e.refinement->motion;
    e.refined = true;
    if (moved_deg > o.max_refinement_deg || moved_mm > o.max_refinement_mm)
      AddFlag(e, "refinement-moved-far");
  } else {
    AddFlag(e, "refinement-rejected");
  }
}

double TwistAbout(const Eigen::Matrix3d& relative, const Eigen::Vector3d& axis) {
  Eigen::Quaterniond q(relative);
  double t = 2.0 * std::atan2(q.vec().dot(axis), q.w());
  if (t > M_PI) t -= 2 * M_PI;
  if (t < -M_PI) t += 2 * M_PI;
  return t;
}

// The ends of a bone along its long axis in the reference posture; which is proximal is told
// by the neighbour the bone articulates with.
struct Ends {
  Eigen::Vector3d proximal, distal;
};

Ends EndsOf(const ReferenceBone& r, const Eigen::Vector3d& toward_proximal) {
  double lo = 1e18, hi = -1e18;
  for (const auto& p : r.points.points) {
    const double t = (p - r.points.centroid).dot(r.long_axis);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  Ends e{r.points.centroid + lo * r.long_axis, r.points.centroid + hi * r.long_axis};
  if ((e.distal - toward_proximal).norm() < (e.proximal - toward_proximal).norm())
    std::swap(e.proximal, e.distal);
  return e;
}

// Is cluster `c` of a bone anatomically possible next to its neighbour's chosen pose? A joint
// keeps its bones together (the ends that articulate stay within a few millimetres of where
// they were) and hardly twists about the bone's long axis: a bone estimated end over end, or
// turned half about its axis, is neither.
struct Plausibility {
  double twist = 0;   // radians, about the bone's long axis, relative to the neighbour
  double gap_mm = 0;  // how much the articulating ends moved apart
  bool plausible = true;
};

}  // namespace

void ResolveByAnatomy(const std::vector<ReferenceBone>& reference,
                      const std::vector<BonePoints>& posture_points,
                      std::vector<BonePoseEstimate>& estimates, const RegistrationOptions& o) {
  constexpr double kMaxTwist = 1.05;  // 60 degrees
  auto estimate_of = [&](Bone b) -> BonePoseEstimate* {
    for (auto& e : estimates) {
      if (e.bone == b && e.status != PoseStatus::kDiscarded) return &e;
    }
    return nullptr;
  };
  auto reference_of = [&](Bone b) -> const ReferenceBone* {
    for (const auto& r : reference) {
      if (r.points.bone == b) return &r;
    }
    return nullptr;
  };
  std::vector<Bone> order = {kRootBone};
  for (Joint j : JointsInTreeOrder()) order.push_back(InfoOf(j).child);
  for (Bone b : order) {
    BonePoseEstimate* e = estimate_of(b);
    const auto parent_joint = ParentJointOf(b);
    // MC2, the root, is judged against MC3, which lies beside it.
    const Bone neighbour_bone = parent_joint ? InfoOf(*parent_joint).parent : Bone::kMC3;
    const BonePoseEstimate* neighbour = estimate_of(neighbour_bone);
    const ReferenceBone* rb = reference_of(b);
    const ReferenceBone* rn = reference_of(neighbour_bone);
    if (!e || !neighbour || !rb || !rn || e->clusters.empty()) continue;
    // A fallback's pose is ICP's from its best start, not a cluster's; a discarded one has none.
    if (e->status == PoseStatus::kDiscarded || Contains(e->flags, "fallback")) continue;

    // Articulating ends: a phalanx's base meets its parent's head; metacarpals sit base to base.
    const bool base_to_base = !parent_joint || InfoOf(*parent_joint).kind == JointKind::kCMC ||
                              InfoOf(*parent_joint).kind == JointKind::kIMC;
    const Ends eb = EndsOf(*rb, rn->points.centroid);
    const Ends en = EndsOf(*rn, base_to_base ? eb.proximal : rb->points.centroid);
    const Eigen::Vector3d& here = eb.proximal;
    const Eigen::Vector3d& there = base_to_base ? en.proximal : en.distal;
    const double gap0 = (here - there).norm();
    // Joints move their ends apart by up to about half their distance (metacarpal bases fan
    // out); a bone end over end moves them by its length.
    const double tolerance = 4.0 + 0.5 * gap0;
    auto judge = [&](const PoseCluster& c) {
      Plausibility p;
      const RigidTransform m =
          RigidTransform::FromCentroidDisplacement(c.rotation, c.displacement, e->centroid);
      p.twist = TwistAbout(neighbour->motion.rotation.transpose() * c.rotation, rb->long_axis);
      p.gap_mm = (m * here - neighbour->motion * there).norm() - gap0;
      p.plausible = std::abs(p.twist) <= kMaxTwist && p.gap_mm <= tolerance;
      return p;
    };

    const bool ambiguous = Contains(e->flags, "ambiguous");
    const int current = e->chosen_cluster;
    int best = -1;
    double best_score = 1e18;
    for (size_t k = 0; k < e->clusters.size(); ++k) {
      const PoseCluster& c = e->clusters[k];
      if (c.size < o.min_cluster_size) break;
      // Among comparable clusters the most natural wins; otherwise the largest plausible one.
      if (ambiguous && c.size < o.ambiguity_ratio * e->clusters[0].size && best >= 0) break;
      const Plausibility p = judge(c);
      if (!p.plausible) continue;
      const double score = ambiguous ? std::abs(p.twist) : static_cast<double>(k);
      if (score < best_score) {
        best_score = score;
        best = static_cast<int>(k);
      }
      if (!ambiguous) break;
    }
    if (best == current) {
      if (ambiguous) AddFlag(*e, "anatomy-agrees");
      continue;
    }
    const BonePoints* y = nullptr;
    for (const auto& pp : posture_points) {
      if (pp.bone == b) y = &pp;
    }
    const IcpTarget target(y->points, o.icp.normal_neighbours);
    if (best >= 0) {
      Choose(*e, best, *rb, &target, o);
      AddFlag(*e, "chosen-by-anatomy");
      UpdateStatus(*e);
      continue;
    }
    // No cluster is possible: the repeats agreed on a symmetric twin of the pose. Its half
    // turns about the bone's principal axes are tried, refined, and the plausible one that
    // fits best is taken, for a person to confirm.
    const PoseCluster& top = e->clusters[current >= 0 ? current : 0];
    double best_rms = 1e18;
    std::optional<PoseCluster> twin;
    for (int a = 0; a < 3; ++a) {
      PoseCluster c = top;
      c.rotation = top.rotation * Rot(rb->principal_axes.col(a), M_PI);  // about the centroid
      const RigidTransform start =
          RigidTransform::FromCentroidDisplacement(c.rotation, c.displacement, e->centroid);
      const IcpResult r = target.Refine(rb->points.points, start, o.icp);
      c.rotation = r.motion.rotation;
      c.displacement = r.motion.CentroidDisplacement(e->centroid);
      if (!judge(c).plausible || r.pairs == 0 || r.rms_mm >= best_rms) continue;
      best_rms = r.rms_mm;
      twin = c;
    }
    if (!twin) {
      AddFlag(*e, "implausible");
      UpdateStatus(*e);
      continue;
    }
    // The twin keeps its source cluster's size and spread: the repeats found it, turned.
    e->clusters.push_back(*twin);
    Choose(*e, static_cast<int>(e->clusters.size()) - 1, *rb, &target, o);
    AddFlag(*e, "chosen-by-anatomy");
    AddFlag(*e, "symmetric-twin");
    e->status = PoseStatus::kFlagged;
  }
}

bool HasFlag(const BonePoseEstimate& e, std::string_view flag) {
  return Contains(e.flags, flag);
}

void AddFlag(BonePoseEstimate& e, std::string flag) {
  if (!HasFlag(e, flag)) e.flags.push_back(std::move(flag));
}

void FlagPoorFits(std::vector<BonePoseEstimate>& estimates, const RegistrationOptions& o) {
  std::vector<double> rms;
  for (const auto& e : estimates) {
    if (e.refined && e.status != PoseStatus::kDiscarded) rms.push_back(e.refinement->rms_mm);
  }
  if (rms.size() < 3) return;  // too few bones to know what a good fit looks like here
  std::nth_element(rms.begin(), rms.begin() + static_cast<std::ptrdiff_t>(rms.size() / 2),
                   rms.end());
  const double limit = o.poor_fit_factor * rms[rms.size() / 2];
  for (auto& e : estimates) {
    if (e.refined && e.status != PoseStatus::kDiscarded && e.refinement->rms_mm > limit) {
      AddFlag(e, "poor-fit");
      UpdateStatus(e);
    }
  }
}

namespace {

// What each flag tells a person. Measured on the phantom at 0.38, 0.76 and 0.4 x 0.4 x 0.8 mm
// (tests/bench/registration_bench, share of poses off by more than 2 degrees): fallback
// 100 %, poor-fit 54-68 %, but refinement-moved-far 9-45 %, chosen-by-anatomy 0-75 % and an
// ambiguity that anatomy settled 27-65 %: those are notes on how the pose was found, not
// reasons to review it. Priority 1 is looked at first; 0 is a note only.
struct FlagRule {
  std::string_view flag;
  int priority;
};
constexpr FlagRule kFlagRules[] = {
    {"no-points", 1},
    {"no-estimate", 1},
    {"cluster-too-small", 1},
    {"implausible", 1},
    {"fallback", 1},
    {"image-mismatch", 1},   // registration into an image: image_registration.h
    {"chosen-by-image", 1},  // the same: the points and the image disagree
    {"poor-fit", 2},
    {"few-repeats", 2},
    {"ambiguous", 2},
    {"fallback-from-parent", 0},
    {"fallback-from-principal-axes", 0},
    {"fallback-from-small-cluster", 0},
    {"fallback-one-start", 0},
    {"chosen-by-anatomy", 0},
    {"anatomy-agrees", 0},
    {"symmetric-twin", 0},
    {"refinement-moved-far", 0},
    {"refinement-rejected", 0},
};

int PriorityOf(std::string_view flag, const BonePoseEstimate& e) {
  // An ambiguity the neighbouring bone settled is a note; one nothing settled is a reason.
  if (flag == "ambiguous" &&
      (Contains(e.flags, "anatomy-agrees") || Contains(e.flags, "chosen-by-anatomy")))
    return 0;
  for (const FlagRule& r : kFlagRules) {
    if (r.flag == flag) return r.priority;
  }
  return 2;  // a flag without a rule is a reason to look
}

// Read from the flags before ClassifyFlags splits them.
std::string PathOf(const BonePoseEstimate& e) {
  if (e.status == PoseStatus::kDiscarded) return "none";
  if (Contains(e.flags, "fallback-from-parent")) return "fallback-from-parent";
  if (Contains(e.flags, "fallback-from-principal-axes")) return "fallback-from-principal-axes";
  if (Contains(e.flags, "fallback-from-small-cluster")) return "fallback-from-small-cluster";
  if (Contains(e.flags, "chosen-by-anatomy")) return "clusters-chosen-by-anatomy";
  return "clusters";
}

}  // namespace

void ClassifyFlags(std::vector<BonePoseEstimate>& estimates) {
  for (BonePoseEstimate& e : estimates) {
    std::vector<std::string> reasons;
    e.review_priority = 0;
    e.path = PathOf(e);
    for (std::string& f : e.flags) {
      const int p = PriorityOf(f, e);
      if (p == 0) {
        if (!Contains(e.notes, f)) e.notes.push_back(f);
        continue;
      }
      e.review_priority = e.review_priority == 0 ? p : std::min(e.review_priority, p);
      reasons.push_back(f);
    }
    e.flags = std::move(reasons);
    if (e.status != PoseStatus::kDiscarded)
      e.status = e.flags.empty() ? PoseStatus::kOk : PoseStatus::kFlagged;
  }
}

bool RegistrationOptions::IsValid(std::string* why) const {
  if (repeats < 1 || repeats > 10000) {
    *why = fmt::format("repeats = {} must lie in [1, 10000]", repeats);
    return false;
  }
  if (subsample < 20 || !(cluster_threshold_deg > 0 && cluster_threshold_deg < 90) ||
      min_cluster_size < 1 || !(ambiguity_ratio > 0 && ambiguity_ratio <= 1)) {
    *why =
        "registration needs subsample >= 20, a cluster threshold in (0, 90) degrees, "
        "min_cluster_size >= 1 and an ambiguity ratio in (0, 1]";
    return false;
  }
  return clustering.IsValid(why) && icp.IsValid(why);
}

ReferenceBone PrepareReferenceBone(BonePoints points, const RegistrationOptions& options) {
  ReferenceBone r;
  r.triples = TriplePointSet::Build(points, options.subsample,
                                    MixSeed(options.seed, 0xBE5Eu + Index(points.bone)));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points.points)
    cov += (p - points.centroid) * (p - points.centroid).transpose();
  const Eigen::Matrix3d v = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  r.principal_axes << v.col(2), v.col(1), v.col(0);
  r.long_axis = v.col(2);
  r.points = std::move(points);
  return r;
}

BonePoseEstimate RegisterBone(const ReferenceBone& reference, const BonePoints& y,
                              const std::string& posture, const RegistrationOptions& o,
                              ParallelFor& parallel) {
  BonePoseEstimate e;
  e.bone = reference.points.bone;
  e.posture = posture;
  e.centroid = reference.points.centroid;
  const uint64_t seed = BoneSeed(o, posture, e.bone);
  const TriplePointSet y_triples = TriplePointSet::Build(y, o.subsample, MixSeed(seed, 1));
  // Clustering asks only whether a point lies within fit_tolerance of Y: distances beyond it
  // need not be known, and the grid's margin need only hold a point that close (plus a
  // half cell of rounding), which keeps a small bone's grid a third smaller. The margin is a
  // whole number of cells, so the cells lie where a wider grid's would.
  constexpr double kCell = 0.5;
  const PointDistanceGrid y_distance = PointDistanceGrid::Build(
      y.points, kCell, kCell * std::ceil((o.clustering.fit_tolerance_mm + 1.0) / kCell));
  Rng table_rng(MixSeed(seed, 2));
  const CongruentTripleTables tables =
      CongruentTripleTables::Build(reference.triples, y_triples, o.clustering, table_rng);

  std::vector<std::optional<ClusteringEstimate>> results(static_cast<size_t>(o.repeats));
  parallel.Run(o.repeats, [&](int64_t r) {
    Rng rng(MixSeed(seed, 100 + static_cast<uint64_t>(r)));
    results[r] = EstimatePoseByClustering(reference.triples, y_triples, tables, y_distance,
                                          e.centroid, o.clustering, rng);
  });
  std::vector<Repeat> repeats;
  for (const auto& r : results) {
    if (!r) continue;
    repeats.push_back({r->motion.rotation, r->motion.CentroidDisplacement(e.centroid),
                       Eigen::Quaterniond(r->motion.rotation)});
  }
  e.repeats = static_cast<int>(repeats.size());
  if (repeats.empty()) {
    e.status = PoseStatus::kDiscarded;
    AddFlag(e, "no-estimate");
    return e;
  }
  if (2 * e.repeats < o.repeats) AddFlag(e, "few-repeats");
  for (const auto& members : ClusterRotations(repeats, DegToRad(o.cluster_threshold_deg))) {
    e.clusters.push_back(Summarise(repeats, members));
  }
  const IcpTarget target(y.points, o.icp.normal_neighbours);
  Choose(e, 0, reference, &target, o);
  // A competing cluster of comparable size is an ambiguity only if it is another pose: spread
  // repeats of one pose refine to the same place.
  for (size_t k = 1; k < e.clusters.size(); ++k) {
    const PoseCluster& c = e.clusters[k];
    if (c.size < o.ambiguity_ratio * e.clusters[0].size) break;
    if (!o.refine || !e.refined) {
      AddFlag(e, "ambiguous");
      break;
    }
    const IcpResult r = target.Refine(
        reference.points.points,
        RigidTransform::FromCentroidDisplacement(c.rotation, c.displacement, e.centroid), o.icp);
    const bool same =
        AngDist(r.motion.rotation, e.motion.rotation) < DegToRad(2.0) &&
        (r.motion.CentroidDisplacement(e.centroid) - e.motion.CentroidDisplacement(e.centroid))
                .norm() < 1.0;
    if (!same) {
      AddFlag(e, "ambiguous");
      break;
    }
  }
  UpdateStatus(e);
  return e;
}

namespace {

// Principal axes (columns, largest first) of points about their centroid.
Eigen::Matrix3d PrincipalAxes(std::span<const Eigen::Vector3d> points,
                              const Eigen::Vector3d& centroid) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - centroid) * (p - centroid).transpose();
  const Eigen::Matrix3d v = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors();
  Eigen::Matrix3d out;
  out << v.col(2), v.col(1), v.col(0);
  if (out.determinant() < 0) out.col(2) *= -1;
  return out;
}

Eigen::Vector3d CentroidOf(std::span<const Eigen::Vector3d> points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  return points.empty() ? c : Eigen::Vector3d(c / static_cast<double>(points.size()));
}

}  // namespace

void FallBackWhereClusteringFailed(const std::vector<ReferenceBone>& reference,
                                   const std::vector<BonePoints>& posture_points,
                                   std::vector<BonePoseEstimate>& estimates,
                                   const RegistrationOptions& o) {
  const auto find = [&](Bone b) -> BonePoseEstimate* {
    for (BonePoseEstimate& e : estimates)
      if (e.bone == b) return &e;
    return nullptr;
  };
  // Parents first, so that a phalanx may start from a parent that fell back itself.
  std::vector<Bone> order = {kRootBone};
  for (Joint j : JointsInTreeOrder()) order.push_back(InfoOf(j).child);
  for (Bone b : order) {
    BonePoseEstimate* e = find(b);
    // No mode at all, or one too small to be a pose: both leave a segmented bone without one.
    if (!e || (e->repeats > 0 && !Contains(e->flags, "cluster-too-small"))) continue;
    const ReferenceBone* ref = nullptr;
    for (const ReferenceBone& r : reference)
      if (r.points.bone == b) ref = &r;
    const BonePoints* y = nullptr;
    for (const BonePoints& p : posture_points)
      if (p.bone == b) y = &p;
    if (!ref || !y || y->points.size() < 3 || ref->points.points.size() < 3) continue;

    // Starts: the parent's motion (the joint between them moved least), and the four
    // proper alignments of the principal axes (the sign of each axis is unknown).
    std::vector<std::pair<std::string, RigidTransform>> starts;
    if (e->chosen_cluster >= 0) starts.push_back({"small-cluster", e->clustered_motion});
    if (const auto pj = ParentJointOf(b)) {
      const BonePoseEstimate* parent = find(InfoOf(*pj).parent);
      if (parent && parent->status != PoseStatus::kDiscarded)
        starts.push_back({"parent", parent->motion});
    }
    const Eigen::Vector3d y_centroid = CentroidOf(y->points);
    const Eigen::Matrix3d ref_axes = PrincipalAxes(ref->points.points, ref->points.centroid);
    const Eigen::Matrix3d y_axes = PrincipalAxes(y->points, y_centroid);
    for (const Eigen::Vector3d& flip : {Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(-1, -1, 1),
                                        Eigen::Vector3d(-1, 1, -1), Eigen::Vector3d(1, -1, -1)}) {
      const Eigen::Matrix3d r = y_axes * flip.asDiagonal() * ref_axes.transpose();
      starts.push_back(
          {"principal-axes", RigidTransform::FromCentroidDisplacement(
                                 r, y_centroid - ref->points.centroid, ref->points.centroid)});
    }
    const IcpTarget target(y->points, o.icp.normal_neighbours);
    std::optional<IcpResult> best;
    std::string best_source;
    std::vector<IcpResult> results;
    for (const auto& [source, start] : starts) {
      IcpResult r = target.Refine(ref->points.points, start, o.icp);
      if (r.pairs < 3) continue;
      results.push_back(r);
      if (!best || r.rms_mm < best->rms_mm) {
        best = r;
        best_source = source;
      }
    }
    if (!best) continue;  // stays discarded with its no-estimate flag
    // σ as for clustered poses, over the starts that reached the same pose (eqs. 5-6 with
    // the starts as repeats): a fallback found from one start only is marked so.
    int agreeing = 0;
    double sum_r2 = 0, sum_t2 = 0;
    for (const IcpResult& r : results) {
      const double dr = AngDist(r.motion.rotation, best->motion.rotation);
      const double dt = (r.motion.CentroidDisplacement(e->centroid) -
                         best->motion.CentroidDisplacement(e->centroid))
                            .norm();
      if (dr > DegToRad(5.0) || dt > 1.0) continue;
      ++agreeing;
      sum_r2 += dr * dr;
      sum_t2 += dt * dt;
    }
    e->motion = best->motion;
    e->clustered_motion = best->motion;
    e->refinement = *best;
    e->refined = true;
    // Starts that agree converge to one minimum, so their spread says little of the error:
    // a fallback's σ is at least 5° and 1 mm, so that a fit weights it little (eq. 16).
    e->sigma_r = std::max(DegToRad(5.0), std::sqrt(sum_r2 / std::max(1, agreeing)));
    e->sigma_t = std::max(1.0, std::sqrt(sum_t2 / std::max(1, agreeing)));
    e->chosen_cluster = -1;  // ICP's pose, not a cluster's (the clusters stay, for a review)
    // What the clusters said no longer describes the pose: an ambiguity between small clusters
    // included (nothing would settle it: the anatomy checks leave fallbacks alone).
    for (const char* gone : {"no-estimate", "cluster-too-small", "ambiguous"})
      e->flags.erase(std::remove(e->flags.begin(), e->flags.end(), gone), e->flags.end());
    AddFlag(*e, "fallback");
    AddFlag(*e, "fallback-from-" + best_source);
    if (agreeing < 2) AddFlag(*e, "fallback-one-start");
    e->status = PoseStatus::kFlagged;
  }
}

std::vector<std::vector<BonePoseEstimate>> RegisterPostures(
    const std::vector<ReferenceBone>& reference, const std::vector<PosturePoints>& postures,
    const RegistrationOptions& o, ParallelFor& parallel, Progress& progress) {
  // Every (posture, bone) pair is one work item, so all cores stay busy across postures.
  struct Item {
    size_t posture;
    const ReferenceBone* reference;
    const BonePoints* points;
  };
  std::vector<Item> work;
  for (size_t p = 0; p < postures.size(); ++p) {
    for (const ReferenceBone& r : reference) {
      for (const BonePoints& b : postures[p].points) {
        if (b.bone == r.points.bone) work.push_back({p, &r, &b});
      }
    }
  }
  std::vector<BonePoseEstimate> estimates(work.size());
  std::atomic<int64_t> done{0};
  const int64_t total = static_cast<int64_t>(work.size());
  parallel.Run(total, [&](int64_t i) {
    const Item& w = work[static_cast<size_t>(i)];
    if (w.points->points.size() < 3 || w.reference->points.points.size() < 3) {
      // A bone segmented in both label maps is always answered, with what happened.
      BonePoseEstimate& e = estimates[static_cast<size_t>(i)];
      e.bone = w.points->bone;
      e.posture = postures[w.posture].name;
      e.centroid = w.reference->points.centroid;
      e.status = PoseStatus::kDiscarded;
      AddFlag(e, "no-points");
    } else {
      estimates[static_cast<size_t>(i)] =
          RegisterBone(*w.reference, *w.points, postures[w.posture].name, o, Serial());
    }
    progress.Update(++done, total,
                    fmt::format("{} {}", postures[w.posture].name, NameOf(w.points->bone)));
  });
  std::vector<std::vector<BonePoseEstimate>> out(postures.size());
  for (size_t i = 0; i < work.size(); ++i) out[work[i].posture].push_back(std::move(estimates[i]));
  parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t p) {
    FallBackWhereClusteringFailed(reference, postures[static_cast<size_t>(p)].points,
                                  out[static_cast<size_t>(p)], o);
    ResolveByAnatomy(reference, postures[static_cast<size_t>(p)].points,
                     out[static_cast<size_t>(p)], o);
    FlagPoorFits(out[static_cast<size_t>(p)], o);
    ClassifyFlags(out[static_cast<size_t>(p)]);
  });
  return out;
}

std::vector<BonePoseEstimate> RegisterPosture(const std::vector<ReferenceBone>& reference,
                                              const std::vector<BonePoints>& posture_points,
                                              const std::string& posture,
                                              const RegistrationOptions& o, ParallelFor& parallel,
                                              Progress& progress) {
  std::vector<PosturePoints> one(1);
  one[0].name = posture;
  one[0].points = posture_points;
  return std::move(RegisterPostures(reference, one, o, parallel, progress)[0]);
}

}  // namespace handkin
