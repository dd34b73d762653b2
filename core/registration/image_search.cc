#include "core/registration/image_search.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "core/geometry/distance_transform.h"
#include "core/geometry/rotation.h"
#include "core/util/random.h"
#include "core/volume/interpolation.h"
#include "core/volume/resampling.h"

namespace handkin {
namespace {

// A metacarpal at 0.2 mm in a generous box is about 8e6 voxels.
constexpr double kMaxTemplateBoxVoxels = 64e6;

// A bone's template with the extent of its mask along the long axis (mm from the centroid;
// the axis's sign is settled once all bones are known).
struct Draft {
  BoneTemplate t;
  double lo = 0, hi = 0;
};

// Up to `keep` of the positions and values, in a fixed random order.
TemplateSamples Shuffled(std::vector<Eigen::Vector3d> positions, std::vector<float> values,
                         size_t keep, Rng& rng) {
  std::vector<size_t> order(positions.size());
  std::iota(order.begin(), order.end(), size_t{0});
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.UniformInt(i)]);
  keep = std::min(keep, order.size());
  TemplateSamples out;
  out.positions.reserve(keep);
  out.values.reserve(keep);
  for (size_t q = 0; q < keep; ++q) {
    out.positions.push_back(positions[order[q]]);
    out.values.push_back(values[order[q]]);
  }
  return out;
}

// A pyramid level of the posture (or reference) image and the neighbourhood its templates
// reach into. Coarsened averages whole blocks of voxels, so a level no coarser than the image
// (0.75 mm on a grid of 0.5 mm or coarser) is the image itself, not a copy of it.
class CoarseLevel {
 public:
  CoarseLevel(const GreyVolume& image, double voxel_mm, double neighbourhood_mm)
      : source_(image), neighbourhood_mm_(neighbourhood_mm) {
    const Eigen::Vector3d spacing = image.grid.Spacing();
    bool coarser = false;
    for (int a = 0; a < 3; ++a) coarser |= std::llround(voxel_mm / spacing[a]) > 1;
    if (coarser) owned_ = Coarsened(image, voxel_mm);
  }
  CoarseLevel(const CoarseLevel&) = delete;
  CoarseLevel& operator=(const CoarseLevel&) = delete;
  const GreyVolume& image() const { return owned_ ? *owned_ : source_; }
  double neighbourhood_mm() const { return neighbourhood_mm_; }

 private:
  const GreyVolume& source_;
  std::optional<GreyVolume> owned_;
  double neighbourhood_mm_;
};

// The level of the root (and of a bone whose parent is not segmented), and of the others.
struct CoarseLevels {
  CoarseLevel root, joint;
  CoarseLevels(const GreyVolume& image, const ImageSearchOptions& o)
      : root(image, o.coarse_voxel_mm, o.coarse_neighbourhood_mm),
        joint(image, o.joint_coarse_voxel_mm, o.joint_coarse_neighbourhood_mm) {}
  const CoarseLevel& Of(const BoneTemplate& t) const { return t.root_level ? root : joint; }
};

double WidestNeighbourhood(const ImageSearchOptions& o) {
  return std::max({o.neighbourhood_mm, o.coarse_neighbourhood_mm, o.joint_coarse_neighbourhood_mm});
}

Draft MakeOne(const LabelVolume& labels, const GreyVolume& image, const CoarseLevel& level,
              Bone bone, bool root_level, const VoxelBox& box, const ImageSearchOptions& o) {
  Draft d;
  d.t.bone = bone;
  d.t.root_level = root_level;
  const GreyVolume& coarse = level.image();
  const Eigen::Vector3d spacing = labels.grid.Spacing();
  const double voxel = spacing.mean();
  const double widest = std::max(o.neighbourhood_mm, level.neighbourhood_mm());
  const int pad = static_cast<int>(std::ceil(widest / spacing.minCoeff())) + 1;
  std::array<int64_t, 3> origin;
  std::array<int, 3> n;
  for (int a = 0; a < 3; ++a) {
    origin[a] = box.lo[a] - pad;
    n[a] = static_cast<int>(box.hi[a] - box.lo[a] + 1 + 2 * pad);
  }
  const uint8_t code = LabelVolume::CodeOf(bone);
  const size_t count = static_cast<size_t>(n[0]) * n[1] * n[2];
  std::vector<uint8_t> mask(count, 0), other(count, 0);
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        const int64_t gi = origin[0] + i, gj = origin[1] + j, gk = origin[2] + k;
        const size_t p = static_cast<size_t>(i + n[0] * (j + static_cast<int64_t>(n[1]) * k));
        if (!labels.grid.Contains(gi, gj, gk)) {
          other[p] = 1;  // outside the scan: nothing to compare
          continue;
        }
        const uint8_t c = labels.bone_codes[static_cast<size_t>(labels.grid.Linear(gi, gj, gk))];
        mask[p] = c == code;
        other[p] = c != 0 && c != code;
      }
    }
  }
  const std::vector<double> d2 = SquaredDistanceTransform(mask, n);
  const double reach2 = std::pow(o.neighbourhood_mm / voxel, 2);
  const double coarse_reach2 = std::pow(level.neighbourhood_mm() / voxel, 2);
  const Eigen::Matrix3d to_coarse = coarse.grid.index_to_scanner.inverse().topLeftCorner<3, 3>();
  const Eigen::Vector3d coarse_origin =
      coarse.grid.index_to_scanner.inverse().topRightCorner<3, 1>();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  int64_t inside = 0;
  std::vector<Eigen::Vector3d> positions, coarse_positions;
  std::vector<float> values, coarse_values;
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        const size_t p = static_cast<size_t>(i + n[0] * (j + static_cast<int64_t>(n[1]) * k));
        if (other[p] || (d2[p] > reach2 && d2[p] > coarse_reach2)) continue;
        const Eigen::Vector3d ijk(static_cast<double>(origin[0] + i),
                                  static_cast<double>(origin[1] + j),
                                  static_cast<double>(origin[2] + k));
        const Eigen::Vector3d x = labels.grid.IndexToScanner(ijk);
        if (d2[p] <= coarse_reach2) {
          coarse_positions.push_back(x);
          coarse_values.push_back(
              static_cast<float>(SampleLinear(coarse, to_coarse * x + coarse_origin)));
        }
        if (d2[p] > reach2) continue;
        positions.push_back(x);
        values.push_back(image.values[static_cast<size_t>(
            labels.grid.Linear(origin[0] + i, origin[1] + j, origin[2] + k))]);
        if (mask[p]) {
          sum += x;
          outer += x * x.transpose();
          ++inside;
        }
      }
    }
  }
  if (inside == 0) return d;
  d.t.centroid = sum / static_cast<double>(inside);
  const Eigen::Matrix3d cov =
      outer / static_cast<double>(inside) - d.t.centroid * d.t.centroid.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  d.t.long_axis = eig.eigenvectors().col(2).normalized();
  Rng rng(MixSeed(o.seed, static_cast<uint64_t>(Index(bone))));
  const size_t keep = static_cast<size_t>(std::max(o.template_samples, o.search_samples));
  d.t.fine = Shuffled(std::move(positions), std::move(values), keep, rng);
  d.t.coarse = Shuffled(std::move(coarse_positions), std::move(coarse_values), keep, rng);
  // The mask's extent along the long axis, from its voxels (the template's first positions
  // would do too, but the ends are what the pivots need).
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        if (!mask[static_cast<size_t>(i + n[0] * (j + static_cast<int64_t>(n[1]) * k))]) continue;
        const Eigen::Vector3d x = labels.grid.IndexToScanner(
            Eigen::Vector3d(static_cast<double>(origin[0] + i), static_cast<double>(origin[1] + j),
                            static_cast<double>(origin[2] + k)));
        const double s = (x - d.t.centroid).dot(d.t.long_axis);
        d.lo = std::min(d.lo, s);
        d.hi = std::max(d.hi, s);
      }
    }
  }
  return d;
}

// Points the long axis of `d` toward `toward` (its extents follow).
void OrientToward(Draft& d, const Eigen::Vector3d& toward) {
  if (d.t.long_axis.dot(toward - d.t.centroid) >= 0) return;
  d.t.long_axis = -d.t.long_axis;
  std::swap(d.lo, d.hi);
  d.lo = -d.lo;
  d.hi = -d.hi;
}

// Sets every bone's long axis to point away from its parent (a metacarpal: toward its
// phalanx) and its pivot: for a phalanx, the gap between its base and its parent's head moved
// into the head by a fifth of the parent's half-length (about the head's radius, where the
// joint's axes pass); for a metacarpal, its base.
void SetPivots(std::vector<Draft>& drafts) {
  std::array<Draft*, kBoneCount> of{};
  for (Draft& d : drafts) of[Index(d.t.bone)] = &d;
  for (const JointInfo& j : AllJoints()) {
    Draft* child = of[Index(j.child)];
    if (!child) continue;
    const bool phalanx = j.kind == JointKind::kMCP || j.kind == JointKind::kPIP ||
                         j.kind == JointKind::kDIP || j.kind == JointKind::kIP;
    if (phalanx) {
      Draft* parent = of[Index(j.parent)];
      if (!parent) continue;
      OrientToward(*child, child->t.centroid + (child->t.centroid - parent->t.centroid));
      OrientToward(*parent, child->t.centroid);
      const Eigen::Vector3d base = child->t.centroid + child->lo * child->t.long_axis;
      const Eigen::Vector3d head = parent->t.centroid + parent->hi * parent->t.long_axis;
      child->t.pivot = 0.5 * (base + head) - 0.2 * parent->hi * parent->t.long_axis;
    }
  }
  for (Draft& d : drafts) {
    if (InfoOf(d.t.bone).kind != BoneKind::kMetacarpal) continue;
    const std::vector<Joint> children = ChildJointsOf(d.t.bone);
    for (Joint c : children) {
      const Draft* phalanx = of[Index(InfoOf(c).child)];
      if (phalanx && InfoOf(c).kind == JointKind::kMCP) OrientToward(d, phalanx->t.centroid);
    }
    d.t.pivot = d.t.centroid + d.lo * d.t.long_axis;
  }
}

// The range a joint kind's distal bone is looked for in: its long axis within a cone about
// where it pointed in the reference posture, and a few twists about itself. Generous: the
// reference posture may be flexed already, and wrong candidates lose on the image anyway.
struct Range {
  double cone_deg;
  std::vector<double> twists_deg;
};
Range RangeOf(JointKind kind) {
  switch (kind) {
    case JointKind::kCMC:  // the thumb's base: flexion, abduction and axial turn of 60-80 deg
      return {80, {-30, -20, -10, 0, 10, 20, 30}};
    case JointKind::kIMC: return {12, {-6, 0, 6}};
    case JointKind::kMCP:  // hyperextension to full flexion, with some axial turn
      return {110, {-20, -10, 0, 10, 20}};
    case JointKind::kPIP: return {125, {-10, 0, 10}};
    case JointKind::kDIP:
    case JointKind::kIP: return {100, {-10, 0, 10}};
  }
  return {90, {0}};
}

// Evenly spread unit vectors within `cone_deg` of `axis`, about `step_deg` apart (a Fibonacci
// lattice on the sphere, the cap kept).
std::vector<Eigen::Vector3d> ConeDirections(const Eigen::Vector3d& axis, double cone_deg,
                                            double step_deg) {
  const double step = DegToRad(step_deg);
  const int total = std::max(8, static_cast<int>(std::ceil(4 * M_PI / (step * step))));
  const double min_cos = std::cos(DegToRad(cone_deg));
  const Eigen::Quaterniond to_axis =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis);
  std::vector<Eigen::Vector3d> out{axis};
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < total; ++i) {
    const double z = 1.0 - (i + 0.5) * 2.0 / total;
    if (z < min_cos) break;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    out.push_back(to_axis * Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z));
  }
  return out;
}

// The motion that turns by `r` about `pivot` (reference frame), then moves as `then`.
RigidTransform TurnAbout(const Eigen::Matrix3d& r, const Eigen::Vector3d& pivot,
                         const RigidTransform& then) {
  return then * RigidTransform{r, pivot - r * pivot};
}

// The NCC with trilinear samples, for the grid's many candidates.
double QuickNcc(const TemplateSamples& t, const RigidTransform& motion, const GreyVolume& image,
                int samples) {
  const Eigen::Matrix4d to_index = image.grid.index_to_scanner.inverse() * motion.ToMatrix();
  const Eigen::Matrix3d m = to_index.topLeftCorner<3, 3>();
  const Eigen::Vector3d c = to_index.topRightCorner<3, 1>();
  const auto& d = image.grid.dims;
  const int n = std::min<int>(samples, static_cast<int>(t.positions.size()));
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int used = 0;
  for (int q = 0; q < n; ++q) {
    const Eigen::Vector3d u = m * t.positions[q] + c;
    if (u.x() < 0 || u.y() < 0 || u.z() < 0 || u.x() > d[0] - 1 || u.y() > d[1] - 1 ||
        u.z() > d[2] - 1)
      continue;
    const double a = SampleLinear(image, u), b = t.values[q];
    sa += a;
    sb += b;
    saa += a * a;
    sbb += b * b;
    sab += a * b;
    ++used;
  }
  if (used < std::max(8, n / 2)) return -1;
  const double k = used;
  const double va = saa - sa * sa / k, vb = sbb - sb * sb / k;
  if (va <= 0 || vb <= 0) return 0;
  return (sab - sa * sb / k) / std::sqrt(va * vb);
}

// 1 - NCC in least-squares form: r_q = a_q - b_q with a, b the centred image and template
// values scaled to unit norm, so that sum r_q^2 = 2 (1 - NCC). Parameters: a rotation vector
// about the bone's centroid (where `start` puts it) and a shift (mm), applied after `start`.
class NccResiduals {
 public:
  NccResiduals(const TemplateSamples& t, const Eigen::Vector3d& centroid, const GreyVolume& image,
               const RigidTransform& start, int samples)
      : t_(t), image_(image), start_(start), n_(std::min<int>(samples, t.positions.size())) {
    centre_ = start * centroid;
    to_index_ = image.grid.index_to_scanner.inverse();
    double mean = 0;
    for (int q = 0; q < n_; ++q) mean += t.values[q];
    mean /= n_;
    b_.resize(n_);
    double norm = 0;
    for (int q = 0; q < n_; ++q) {
      b_[q] = t.values[q] - mean;
      norm += b_[q] * b_[q];
    }
    norm = std::sqrt(std::max(norm, 1e-30));
    for (double& b : b_) b /= norm;
  }
  int size() const { return n_; }

  RigidTransform MotionAt(const double* p) const {
    const Eigen::Matrix3d r = MatrixFromRotationVector(Eigen::Vector3d(p[0], p[1], p[2]));
    const RigidTransform delta{r, centre_ - r * centre_ + Eigen::Vector3d(p[3], p[4], p[5])};
    return delta * start_;
  }

  bool operator()(double const* const* p, double* residuals) const {
    const RigidTransform m = MotionAt(p[0]);
    const Eigen::Matrix4d to_index = to_index_ * m.ToMatrix();
    const Eigen::Matrix3d a = to_index.topLeftCorner<3, 3>();
    const Eigen::Vector3d c = to_index.topRightCorner<3, 1>();
    double mean = 0;
    for (int q = 0; q < n_; ++q) {
      residuals[q] = SampleCubic(image_, a * t_.positions[q] + c);
      mean += residuals[q];
    }
    mean /= n_;
    double norm = 0;
    for (int q = 0; q < n_; ++q) {
      residuals[q] -= mean;
      norm += residuals[q] * residuals[q];
    }
    norm = std::sqrt(std::max(norm, 1e-30));
    for (int q = 0; q < n_; ++q) residuals[q] = residuals[q] / norm - b_[q];
    return true;
  }

 private:
  const TemplateSamples& t_;
  const GreyVolume& image_;
  RigidTransform start_;
  int n_;
  Eigen::Vector3d centre_;
  Eigen::Matrix4d to_index_;
  std::vector<double> b_;
};

// Where a phalanx's joint holds it: its pivot (reference frame) and where its parent's motion
// carries that pivot.
struct JointAnchor {
  Eigen::Vector3d pivot, target;
};

// The joint's pull in least-squares form: sqrt(2 w) (|m pivot - target| - slack) beyond the
// slack, so that its half square is w mm^-2 of NCC.
class JointGap {
 public:
  JointGap(const NccResiduals& motion, const JointAnchor& anchor, const ImageSearchOptions& o)
      : motion_(motion),
        anchor_(anchor),
        slack_(o.joint_slack_mm),
        scale_(std::sqrt(2 * o.joint_weight)) {}
  double Excess(const double* p) const {
    const double gap = (motion_.MotionAt(p) * anchor_.pivot - anchor_.target).norm();
    return std::max(0.0, gap - slack_);
  }
  bool operator()(double const* const* p, double* residual) const {
    residual[0] = scale_ * Excess(p[0]);
    return true;
  }

 private:
  const NccResiduals& motion_;
  JointAnchor anchor_;
  double slack_, scale_;
};

struct Refined {
  RigidTransform motion;
  double score;  // the NCC, less the joint's cost
  double ncc;
};

// Levenberg-Marquardt on the NCC from `start` (held near `anchor` when given).
Refined RefineOnImage(const TemplateSamples& t, const Eigen::Vector3d& centroid,
                      const GreyVolume& image, const RigidTransform& start,
                      const ImageSearchOptions& o, const JointAnchor* anchor) {
  auto* residuals = new NccResiduals(t, centroid, image, start, o.template_samples);
  const NccResiduals& view = *residuals;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<NccResiduals, ceres::CENTRAL>(residuals);
  cost->AddParameterBlock(6);
  cost->SetNumResiduals(view.size());
  std::array<double, 6> p{};
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, p.data());
  const JointGap* gap_view = nullptr;  // owned by its cost function, as `view` is
  if (anchor && o.joint_slack_mm > 0) {
    auto* gap = new JointGap(view, *anchor, o);
    gap_view = gap;
    auto* gap_cost = new ceres::DynamicNumericDiffCostFunction<JointGap, ceres::CENTRAL>(gap);
    gap_cost->AddParameterBlock(6);
    gap_cost->SetNumResiduals(1);
    problem.AddResidualBlock(gap_cost, nullptr, p.data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = o.max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable() || !std::isfinite(summary.final_cost)) return {start, -2.0, -2.0};
  const RigidTransform m = view.MotionAt(p.data());
  // sum r^2 = 2 (1 - NCC); Ceres reports half of it, with the joint's w excess^2.
  const double excess = gap_view ? gap_view->Excess(p.data()) : 0.0;
  const double joint_cost = o.joint_weight * excess * excess;
  return {m, 1.0 - summary.final_cost, 1.0 - summary.final_cost + joint_cost};
}

bool IsPhalanxJoint(JointKind kind) {
  return kind == JointKind::kMCP || kind == JointKind::kPIP || kind == JointKind::kDIP ||
         kind == JointKind::kIP;
}

struct Candidate {
  RigidTransform motion;
  double score;
};

// The best distinct candidates refined on the coarse level, the two best of those on the full
// image; the best there.
std::pair<RigidTransform, double> Settle(const BoneTemplate& t, const GreyVolume& image,
                                         const GreyVolume& coarse,
                                         std::vector<Candidate> candidates, double distinct_deg,
                                         double distinct_mm, const ImageSearchOptions& o,
                                         const JointAnchor* anchor = nullptr) {
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  std::vector<const Candidate*> picked;
  for (const Candidate& c : candidates) {
    if (static_cast<int>(picked.size()) >= o.refine_candidates) break;
    const bool distinct = std::all_of(picked.begin(), picked.end(), [&](const Candidate* p) {
      return RadToDeg(AngDist(p->motion.rotation, c.motion.rotation)) > distinct_deg ||
             (p->motion * t.centroid - c.motion * t.centroid).norm() > distinct_mm;
    });
    if (distinct) picked.push_back(&c);
  }
  std::vector<Refined> rough;
  for (const Candidate* c : picked)
    rough.push_back(RefineOnImage(t.coarse, t.centroid, coarse, c->motion, o, anchor));
  std::sort(rough.begin(), rough.end(),
            [](const Refined& a, const Refined& b) { return a.score > b.score; });
  Refined best{RigidTransform::Identity(), -2.0, -2.0};
  for (size_t k = 0; k < std::min<size_t>(2, rough.size()); ++k) {
    const Refined sharp = RefineOnImage(t.fine, t.centroid, image, rough[k].motion, o, anchor);
    if (sharp.score > best.score) best = sharp;
  }
  return {best.motion, best.ncc};
}

}  // namespace

bool ImageSearchOptions::IsValid(std::string* why) const {
  if (!(neighbourhood_mm > 0 && neighbourhood_mm <= 10) ||
      !(coarse_neighbourhood_mm > 0 && coarse_neighbourhood_mm <= 10) ||
      !(joint_coarse_neighbourhood_mm > 0 && joint_coarse_neighbourhood_mm <= 10)) {
    *why = fmt::format("neighbourhoods {}, {} and {} mm must lie in (0, 10]", neighbourhood_mm,
                       coarse_neighbourhood_mm, joint_coarse_neighbourhood_mm);
    return false;
  }
  if (!(coarse_voxel_mm > 0 && coarse_voxel_mm <= 10) ||
      !(joint_coarse_voxel_mm > 0 && joint_coarse_voxel_mm <= 10)) {
    *why = fmt::format("coarse voxels {} and {} mm must lie in (0, 10]", coarse_voxel_mm,
                       joint_coarse_voxel_mm);
    return false;
  }
  if (template_samples < 50 || search_samples < 50 || template_samples > 100000 ||
      search_samples > 100000) {
    *why = "template_samples and search_samples must lie in [50, 100000]";
    return false;
  }
  if (!(swing_step_deg >= 1 && swing_step_deg <= 30) || !(root_shift_step_mm >= 0.25) ||
      !(root_shift_mm >= 0 && root_shift_mm <= 50) ||
      !(root_turn_deg >= 0 && root_turn_deg <= 45)) {
    *why = "the search grid's steps must be positive and its ranges bounded";
    return false;
  }
  if (!(joint_slack_mm >= 0 && joint_slack_mm <= 50) ||
      !(joint_weight >= 0 && joint_weight <= 10)) {
    *why = "joint_slack_mm must lie in [0, 50] and joint_weight in [0, 10]";
    return false;
  }
  if (refine_candidates < 1 || refine_candidates > 20 || max_iterations < 1) {
    *why = "refine_candidates must lie in [1, 20] and max_iterations be positive";
    return false;
  }
  return true;
}

StatusOr<std::vector<BoneTemplate>> MakeBoneTemplates(const LabelVolume& labels,
                                                      const GreyVolume& image,
                                                      const ImageSearchOptions& o,
                                                      ParallelFor& parallel) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgumentError("image-search-options-invalid", why);
  HANDKIN_RETURN_IF_ERROR(CheckSameGrid(labels.grid, image.grid));
  const auto boxes = labels.BoneBoxes();
  std::vector<Bone> bones;
  const Eigen::Vector3d spacing = labels.grid.Spacing();
  const double widest = WidestNeighbourhood(o);
  for (const auto& info : AllBones()) {
    const VoxelBox& box = boxes[Index(info.bone)];
    if (box.empty()) continue;
    // The padded box is held several times over (mask, distances, positions): bounded before
    // anything is allocated, whatever the voxel size or wherever a bone's stray voxels lie.
    double voxels = 1;
    for (int a = 0; a < 3; ++a)
      voxels *=
          static_cast<double>(box.hi[a] - box.lo[a] + 1) + 2 * (widest / spacing.minCoeff() + 1);
    if (voxels > kMaxTemplateBoxVoxels) {
      return InvalidArgumentError(
          "bone-too-large",
          fmt::format("{}'s box with its neighbourhood holds {:.3g} voxels, over the {:.3g} a "
                      "template may span (stray voxels of the label far from the bone, or a very "
                      "fine grid)",
                      info.name, voxels, kMaxTemplateBoxVoxels));
    }
    bones.push_back(info.bone);
  }
  if (bones.empty())
    return InvalidArgumentError("labels-missing", "the reference label map holds no bone");
  const CoarseLevels levels(image, o);
  std::vector<Draft> drafts(bones.size());
  parallel.Run(static_cast<int64_t>(bones.size()), [&](int64_t i) {
    const Bone b = bones[static_cast<size_t>(i)];
    // Looked for over shifts: the root, and a bone whose parent is not in the label map.
    const std::optional<Joint> up = ParentJointOf(b);
    const bool root = !up || boxes[Index(InfoOf(*up).parent)].empty();
    drafts[static_cast<size_t>(i)] =
        MakeOne(labels, image, root ? levels.root : levels.joint, b, root, boxes[Index(b)], o);
  });
  SetPivots(drafts);
  std::vector<BoneTemplate> out;
  for (Draft& d : drafts) out.push_back(std::move(d.t));
  return out;
}

double TemplateNcc(const TemplateSamples& t, const RigidTransform& motion, const GreyVolume& image,
                   int samples) {
  const NccResiduals r(t, Eigen::Vector3d::Zero(), image, motion, samples);
  std::vector<double> residuals(static_cast<size_t>(r.size()));
  const std::array<double, 6> zero{};
  const double* p = zero.data();
  r(&p, residuals.data());
  double sum = 0;
  for (double v : residuals) sum += v * v;
  return 1.0 - 0.5 * sum;
}

ImageSearchResult SearchBonesInImage(const std::vector<BoneTemplate>& templates,
                                     const GreyVolume& image, const ImageSearchOptions& o,
                                     const BoneMotions* known, const Progress* progress) {
  ImageSearchResult result;
  const CoarseLevels levels(image, o);
  std::array<const BoneTemplate*, kBoneCount> of{};
  for (const BoneTemplate& t : templates) of[Index(t.bone)] = &t;

  auto search_root = [&](const BoneTemplate& t) {
    const GreyVolume& coarse = levels.Of(t).image();
    std::vector<Candidate> candidates;
    const int steps = static_cast<int>(std::floor(o.root_shift_mm / o.root_shift_step_mm));
    std::vector<Eigen::Matrix3d> turns{Eigen::Matrix3d::Identity()};
    if (o.root_turn_deg > 0) {
      for (int a = 0; a < 3; ++a) {
        for (double s : {-1.0, 1.0})
          turns.push_back(Rot(Eigen::Vector3d::Unit(a), s * DegToRad(o.root_turn_deg)));
      }
    }
    for (const Eigen::Matrix3d& r : turns) {
      for (int x = -steps; x <= steps; ++x) {
        for (int y = -steps; y <= steps; ++y) {
          for (int z = -steps; z <= steps; ++z) {
            const RigidTransform m{
                r, t.centroid - r * t.centroid + o.root_shift_step_mm * Eigen::Vector3d(x, y, z)};
            candidates.push_back({m, QuickNcc(t.coarse, m, coarse, o.search_samples)});
          }
        }
      }
    }
    result.candidates[Index(t.bone)] = static_cast<int>(candidates.size());
    return Settle(t, image, coarse, std::move(candidates), 0.5 * o.root_turn_deg,
                  1.5 * o.root_shift_step_mm, o);
  };

  auto search_child = [&](const BoneTemplate& t, JointKind kind, const RigidTransform& parent) {
    const Range range = RangeOf(kind);
    const GreyVolume& coarse = levels.Of(t).image();
    std::vector<Candidate> candidates;
    for (const Eigen::Vector3d& d : ConeDirections(t.long_axis, range.cone_deg, o.swing_step_deg)) {
      const Eigen::Matrix3d swing =
          Eigen::Quaterniond::FromTwoVectors(t.long_axis, d).toRotationMatrix();
      for (double twist : range.twists_deg) {
        const Eigen::Matrix3d r = Rot(d, DegToRad(twist)) * swing;
        const RigidTransform m = TurnAbout(r, t.pivot, parent);
        candidates.push_back({m, QuickNcc(t.coarse, m, coarse, o.search_samples)});
      }
    }
    result.candidates[Index(t.bone)] = static_cast<int>(candidates.size());
    const JointAnchor anchor{t.pivot, parent * t.pivot};
    return Settle(t, image, coarse, std::move(candidates), 2 * o.swing_step_deg, 3.0, o,
                  IsPhalanxJoint(kind) ? &anchor : nullptr);
  };

  // A known motion is taken as it is, with its NCC for the record.
  auto take_known = [&](const BoneTemplate& t) {
    if (!known || !(*known)[Index(t.bone)]) return false;
    result.motions[Index(t.bone)] = (*known)[Index(t.bone)];
    result.ncc[Index(t.bone)] =
        TemplateNcc(t.fine, *result.motions[Index(t.bone)], image, o.template_samples);
    return true;
  };
  if (const BoneTemplate* root = of[Index(kRootBone)]; root && !take_known(*root)) {
    const auto [m, ncc] = search_root(*root);
    result.motions[Index(kRootBone)] = m;
    result.ncc[Index(kRootBone)] = ncc;
  }
  for (Joint j : JointsInTreeOrder()) {
    const JointInfo& info = InfoOf(j);
    const BoneTemplate* t = of[Index(info.child)];
    if (!t || take_known(*t)) continue;
    if (progress && progress->IsCancelled()) {
      result.cancelled = true;
      break;
    }
    const auto& parent = result.motions[Index(info.parent)];
    const auto [m, ncc] = parent ? search_child(*t, info.kind, *parent) : search_root(*t);
    result.motions[Index(info.child)] = m;
    result.ncc[Index(info.child)] = ncc;
  }
  return result;
}

}  // namespace handkin
