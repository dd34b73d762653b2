#include "core/phantom/scan_simulator.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/geometry/rotation.h"
#include "core/phantom/noise_field.h"
#include "core/util/random.h"

namespace handkin {
namespace {

// Tissue signals relative to fatty marrow (balanced FFE: fat and fluid bright, cortex and
// tendon dark).
constexpr double kMarrow = 1.0;
constexpr double kCortex = 0.05;
constexpr double kSoftTissue = 0.33;
constexpr double kFat = 0.55;
constexpr double kTendon = 0.07;
constexpr double kSignalScale = 2000.0;  // int16 grey values, marrow near 2000

double Clamp01(double v) {
  return std::clamp(v, 0.0, 1.0);
}

double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - a - t * ab).norm();
}

// The field of view: a box [lo, hi] in the slab's frame y = tilt^T x.
struct Slab {
  Eigen::Matrix3d tilt;
  Eigen::Vector3d lo, hi;

  Grid GridWith(double h, std::array<int64_t, 3> dims) const {
    Grid g;
    g.dims = dims;
    g.index_to_scanner.setIdentity();
    g.index_to_scanner.topLeftCorner<3, 3>() = tilt * h;
    g.index_to_scanner.topRightCorner<3, 1>() = tilt * (lo + Eigen::Vector3d::Constant(0.5 * h));
    return g;
  }
};

// A bone as it lies in this scan.
struct PlacedBone {
  Bone bone;
  const BoneShape* shape;
  RigidTransform pose;
  Eigen::Vector3d box_lo, box_hi;                         // posed mesh bounds in the slab frame
  double soft_mm;                                         // soft tissue around it
  std::array<std::array<Eigen::Vector3d, 2>, 2> tendons;  // reference-frame segments
  std::array<double, 2> tendon_radius;
  double gain;                         // marrow signal in this scan
  double threshold_offset;             // segmentation threshold offset (mm)
  int64_t slab_k0 = -1, slab_k1 = -1;  // segmentation slices left out, [k0, k1)
};

// Calls f(i, j, k, y) for the voxels of a grid (spacing h, box origin slab.lo) whose centres
// lie in [lo, hi] of the slab frame; y is the centre in the slab frame.
template <typename F>
void ForVoxelsInBox(const Slab& slab, double h, const std::array<int64_t, 3>& dims,
                    const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) {
  std::array<int64_t, 3> a, b;
  for (int d = 0; d < 3; ++d) {
    a[d] = std::max<int64_t>(0, static_cast<int64_t>(std::floor((lo[d] - slab.lo[d]) / h - 0.5)));
    b[d] = std::min<int64_t>(dims[d] - 1,
                             static_cast<int64_t>(std::ceil((hi[d] - slab.lo[d]) / h - 0.5)));
  }
  for (int64_t k = a[2]; k <= b[2]; ++k) {
    for (int64_t j = a[1]; j <= b[1]; ++j) {
      for (int64_t i = a[0]; i <= b[0]; ++i) {
        const Eigen::Vector3d y = slab.lo + h * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
        f(i, j, k, y);
      }
    }
  }
}

double SoftTissueThickness(BoneKind kind) {
  return kind == BoneKind::kMetacarpal ? 7.5 : 3.5;  // the palm is thick, fingers slender
}

std::vector<PlacedBone> PlaceBones(const HandModel& model,
                                   const std::array<RigidTransform, kBoneCount>& poses,
                                   std::span<const Bone> bones, const Eigen::Matrix3d& tilt,
                                   const ScanOptions& options, Rng& rng) {
  std::vector<PlacedBone> placed;
  for (Bone b : bones) {
    PlacedBone p;
    p.bone = b;
    p.shape = &model.bone(b);
    p.pose = poses[Index(b)];
    p.box_lo = Eigen::Vector3d::Constant(1e9);
    p.box_hi = Eigen::Vector3d::Constant(-1e9);
    const Eigen::Matrix3d to_slab = tilt.transpose() * p.pose.rotation;
    const Eigen::Vector3d to_slab_t = tilt.transpose() * p.pose.translation;
    for (const auto& v : p.shape->mesh.vertices) {
      const Eigen::Vector3d y = to_slab * v + to_slab_t;
      p.box_lo = p.box_lo.cwiseMin(y);
      p.box_hi = p.box_hi.cwiseMax(y);
    }
    p.soft_mm = SoftTissueThickness(InfoOf(b).kind);
    // Flexor tendon along the palmar side, a thinner extensor along the dorsal side.
    const Eigen::Vector3d l = p.shape->long_axis;
    const Eigen::Vector3d n = (model.frame().palmar - model.frame().palmar.dot(l) * l).normalized();
    const double r = p.shape->radius_mm;
    for (int side = 0; side < 2; ++side) {
      const double sign = side == 0 ? 1.0 : -1.0;
      const Eigen::Vector3d off = sign * (r + 1.4) * n;
      p.tendons[side] = {p.shape->proximal_end + off - 3.0 * l,
                         p.shape->distal_end + off + 3.0 * l};
      p.tendon_radius[side] = side == 0 ? 1.1 : 0.7;
    }
    p.gain = kMarrow * rng.Uniform(0.85, 1.15);
    p.threshold_offset = rng.Uniform(-options.threshold_spread_mm, options.threshold_spread_mm);
    placed.push_back(p);
  }
  return placed;
}

// Chooses the slab tilt and the field of view around the posed bones.
Slab ChooseSlab(const HandModel& model, const std::array<RigidTransform, kBoneCount>& poses,
                std::span<const Bone> bones, const ScanOptions& options, Rng& rng) {
  Slab slab;
  slab.tilt = Rot(RandomUnitVector(rng), DegToRad(options.max_tilt_deg) * rng.Uniform());
  slab.lo = Eigen::Vector3d::Constant(1e9);
  slab.hi = Eigen::Vector3d::Constant(-1e9);
  for (Bone b : bones) {
    const RigidTransform& pose = poses[Index(b)];
    for (const auto& v : model.bone(b).mesh.vertices) {
      const Eigen::Vector3d y = slab.tilt.transpose() * (pose * v);
      slab.lo = slab.lo.cwiseMin(y);
      slab.hi = slab.hi.cwiseMax(y);
    }
  }
  for (int d = 0; d < 3; ++d) {
    slab.lo[d] -= options.margin_mm * rng.Uniform(1.0, 1.4);
    slab.hi[d] += options.margin_mm * rng.Uniform(1.0, 1.4);
  }
  return slab;
}

// Dark bands of balanced FFE where the off-resonance phase passes through pi: thin stripes
// across bone and tissue alike, different in every scan.
class Banding {
 public:
  Banding(Rng& rng, const Eigen::Vector3d& centre, double depth)
      : direction_(RandomUnitVector(rng)),
        centre_(centre),
        wavelength_(rng.Uniform(40.0, 70.0)),
        curvature_(rng.Uniform(-0.004, 0.004)),
        phase_(rng.Uniform()),
        depth_(depth),
        wobble_(rng.NextU64(), 20.0) {}

  double operator()(const Eigen::Vector3d& x) const {
    if (depth_ <= 0) return 1.0;
    const Eigen::Vector3d d = x - centre_;
    const double psi = (direction_.dot(d) + curvature_ * d.squaredNorm()) / wavelength_ + phase_ +
                       0.25 * wobble_(x);
    const double s = psi - std::floor(psi) - 0.5;
    return 1.0 - depth_ * std::exp(-s * s / (2 * 0.015 * 0.015));
  }

 private:
  Eigen::Vector3d direction_, centre_;
  double wavelength_, curvature_, phase_, depth_;
  NoiseField wobble_;
};

// The grey-value image at the acquisition resolution.
std::vector<float> AcquireImage(const Slab& slab, double h, const std::array<int64_t, 3>& dims,
                                const std::vector<PlacedBone>& placed, const ScanOptions& options,
                                Rng& rng) {
  const int64_t n = dims[0] * dims[1] * dims[2];
  std::vector<float> bone_d(n, 1e9f), skin_d(n, 1e9f), tendon_d(n, 1e9f);
  std::vector<uint8_t> owner(n, 0xFF);
  auto linear = [&](int64_t i, int64_t j, int64_t k) { return i + dims[0] * (j + dims[1] * k); };

  for (size_t bi = 0; bi < placed.size(); ++bi) {
    const PlacedBone& p = placed[bi];
    const RigidTransform to_ref =
        p.pose.Inverse() * RigidTransform{slab.tilt, Eigen::Vector3d::Zero()};
    const double reach = p.soft_mm + 1.0;
    const Eigen::Vector3d sdf_lo = p.shape->sdf.min_corner(), sdf_hi = p.shape->sdf.max_corner();
    ForVoxelsInBox(slab, h, dims, p.box_lo.array() - reach, p.box_hi.array() + reach,
                   [&](int64_t i, int64_t j, int64_t k, const Eigen::Vector3d& y) {
                     const Eigen::Vector3d r = to_ref * y;
                     const int64_t v = linear(i, j, k);
                     const double skin =
                         SegmentDistance(r, p.shape->proximal_end, p.shape->distal_end) -
                         (p.shape->radius_mm + p.soft_mm);
                     skin_d[v] = std::min<float>(skin_d[v], static_cast<float>(skin));
                     for (int t = 0; t < 2; ++t) {
                       const double td = SegmentDistance(r, p.tendons[t][0], p.tendons[t][1]) -
                                         p.tendon_radius[t];
                       tendon_d[v] = std::min<float>(tendon_d[v], static_cast<float>(td));
                     }
                     if ((r.array() < sdf_lo.array()).any() || (r.array() > sdf_hi.array()).any())
                       return;
                     const double d = p.shape->sdf.Sample(r);
                     if (d < bone_d[v]) {
                       bone_d[v] = static_cast<float>(d);
                       owner[v] = static_cast<uint8_t>(bi);
                     }
                   });
  }

  const NoiseField soft_variation(rng.NextU64(), 15.0);
  const NoiseField trabeculae(rng.NextU64(), 0.8);
  Eigen::Vector3d centre = slab.tilt * (0.5 * (slab.lo + slab.hi));
  const Banding banding(rng, centre, options.banding_depth);
  const double sigma = options.noise_sigma * kSignalScale;
  std::vector<RigidTransform> to_ref(placed.size());
  for (size_t bi = 0; bi < placed.size(); ++bi) to_ref[bi] = placed[bi].pose.Inverse();

  std::vector<float> image(n);
  const Eigen::Vector3d x_step = slab.tilt.col(0) * h;
  for (int64_t k = 0; k < dims[2]; ++k) {
    for (int64_t j = 0; j < dims[1]; ++j) {
      const Eigen::Vector3d x_row =
          slab.tilt * (slab.lo + h * Eigen::Vector3d(0.5, j + 0.5, k + 0.5));
      for (int64_t i = 0; i < dims[0]; ++i) {
        const int64_t v = linear(i, j, k);
        const Eigen::Vector3d x = x_row + static_cast<double>(i) * x_step;
        double signal = 0.0;
        const bool in_hand = skin_d[v] < h || owner[v] != 0xFF;
        if (skin_d[v] < h) {
          double soft = kSoftTissue * (1.0 + 0.15 * soft_variation(x));
          soft += (kFat - soft) * Clamp01((skin_d[v] + 2.5) / 1.0);  // subcutaneous fat
          soft += (kTendon - soft) * Clamp01(0.5 - tendon_d[v] / h);
          signal = soft * Clamp01(0.5 - skin_d[v] / h);
        }
        if (owner[v] != 0xFF) {
          const PlacedBone& p = placed[owner[v]];
          const double d = bone_d[v];
          const double f_bone = Clamp01(0.5 - d / h);
          const double f_marrow = Clamp01(0.5 - (d + p.shape->cortex_mm) / h);
          const double marrow = p.gain * (0.9 + 0.1 * trabeculae(to_ref[owner[v]] * x));
          signal = (1 - f_bone) * signal + (f_bone - f_marrow) * kCortex + f_marrow * marrow;
        }
        if (in_hand) signal *= banding(x) * kSignalScale;
        // Magnitude image: Rician noise.
        const double re = signal + sigma * rng.Normal();
        const double im = sigma * rng.Normal();
        image[v] = static_cast<float>(std::sqrt(re * re + im * im));
      }
    }
  }
  return image;
}

// Trilinear interpolation of the acquisition image onto the segmentation grid, as a scanner
// console or the lab's software does. The weights depend on one coordinate each, so they
// are tabulated per axis.
std::vector<int16_t> Interpolate(const std::vector<float>& acq, const std::array<int64_t, 3>& na,
                                 double ha, const std::array<int64_t, 3>& ns, double hs) {
  struct Tap {
    int64_t lower, step;  // offset of the lower neighbour and of the next one along the axis
    float weight;         // of the upper neighbour
  };
  const std::array<int64_t, 3> stride = {1, na[0], na[0] * na[1]};
  std::array<std::vector<Tap>, 3> taps;
  for (int d = 0; d < 3; ++d) {
    taps[d].resize(static_cast<size_t>(ns[d]));
    for (int64_t s = 0; s < ns[d]; ++s) {
      const double u = std::clamp((s + 0.5) * hs / ha - 0.5, 0.0, static_cast<double>(na[d] - 1));
      const int64_t i0 =
          std::min<int64_t>(static_cast<int64_t>(u), std::max<int64_t>(0, na[d] - 2));
      const bool single = na[d] == 1;
      taps[d][s] = {i0 * stride[d], single ? 0 : stride[d],
                    single ? 0.0f : static_cast<float>(u - i0)};
    }
  }
  std::vector<int16_t> out(static_cast<size_t>(ns[0] * ns[1] * ns[2]));
  int16_t* o = out.data();
  for (const Tap& z : taps[2]) {
    for (const Tap& y : taps[1]) {
      const float* plane = acq.data() + z.lower + y.lower;
      for (const Tap& x : taps[0]) {
        const float* c = plane + x.lower;
        const float c00 = c[0] + x.weight * (c[x.step] - c[0]);
        const float c10 = c[y.step] + x.weight * (c[y.step + x.step] - c[y.step]);
        const float c01 = c[z.step] + x.weight * (c[z.step + x.step] - c[z.step]);
        const float c11 =
            c[z.step + y.step] + x.weight * (c[z.step + y.step + x.step] - c[z.step + y.step]);
        const float c0 = c00 + y.weight * (c10 - c00);
        const float c1 = c01 + y.weight * (c11 - c01);
        *o++ = static_cast<int16_t>(std::min(32767.0f, c0 + z.weight * (c1 - c0) + 0.5f));
      }
    }
  }
  return out;
}

}  // namespace

bool ScanOptions::IsValid(std::string* why) const {
  if (!(voxel_mm >= 0.1 && voxel_mm <= 5.0)) {
    *why = fmt::format("voxel size {} mm must lie in [0.1, 5]", voxel_mm);
    return false;
  }
  if (!(acquisition_voxel_mm >= voxel_mm && acquisition_voxel_mm <= 10.0)) {
    *why = fmt::format("acquisition voxel {} mm must lie between the voxel size {} mm and 10 mm",
                       acquisition_voxel_mm, voxel_mm);
    return false;
  }
  if (!(margin_mm >= 0 && margin_mm <= 100 && max_tilt_deg >= 0 && max_tilt_deg <= 45)) {
    *why = "margin must lie in [0, 100] mm and the slab tilt in [0, 45] degrees";
    return false;
  }
  if (!(noise_sigma >= 0 && noise_sigma < 1 && boundary_jitter_mm >= 0 && slice_jitter_mm >= 0 &&
        threshold_spread_mm >= 0 && missing_slab_probability >= 0 &&
        missing_slab_probability <= 1 && banding_depth >= 0 && banding_depth <= 1)) {
    *why = "imperfection amplitudes must be non-negative (probabilities and depths at most 1)";
    return false;
  }
  return true;
}

Scan SimulateScan(const HandModel& model, const std::array<RigidTransform, kBoneCount>& poses,
                  std::span<const Bone> bones, const ScanOptions& options, uint64_t seed) {
  Rng rng(seed);
  Scan scan;
  const Slab slab0 = ChooseSlab(model, poses, bones, options, rng);
  const double ha = options.acquisition_voxel_mm;
  const double hs = options.voxel_mm;
  std::array<int64_t, 3> na, ns;
  Slab slab = slab0;
  for (int d = 0; d < 3; ++d) {
    na[d] = std::max<int64_t>(1, static_cast<int64_t>(std::ceil((slab0.hi[d] - slab0.lo[d]) / ha)));
    slab.hi[d] = slab.lo[d] + na[d] * ha;
    ns[d] = std::max<int64_t>(1, std::llround(na[d] * ha / hs));
  }
  scan.grid = slab.GridWith(hs, ns);
  std::vector<PlacedBone> placed = PlaceBones(model, poses, bones, slab.tilt, options, rng);

  // Segmentation imperfections of this posture.
  std::vector<double> slice_offset(static_cast<size_t>(ns[2]));
  for (double& s : slice_offset) s = rng.Normal(0.0, options.slice_jitter_mm);
  const NoiseField jitter(rng.NextU64(), 2.0);
  for (PlacedBone& p : placed) {
    if (!rng.Bernoulli(options.missing_slab_probability)) continue;
    const double k_lo = (p.box_lo.z() - slab.lo.z()) / hs, k_hi = (p.box_hi.z() - slab.lo.z()) / hs;
    const double thickness = rng.Uniform(0.8, 2.5) / hs;
    const double start = k_lo + (k_hi - k_lo) * rng.Uniform(0.15, 0.85) - 0.5 * thickness;
    p.slab_k0 = static_cast<int64_t>(std::floor(start));
    p.slab_k1 = static_cast<int64_t>(std::ceil(start + thickness));
    scan.imperfections.push_back(
        fmt::format("{}: slices {}..{} not segmented", NameOf(p.bone), p.slab_k0, p.slab_k1 - 1));
  }

  // Labels: the cancellous region of each bone, d < -cortex, with the segmenter's offsets.
  scan.labels.assign(static_cast<size_t>(ns[0] * ns[1] * ns[2]), 0);
  std::vector<RigidTransform> to_ref(placed.size());
  for (size_t bi = 0; bi < placed.size(); ++bi) {
    to_ref[bi] = placed[bi].pose.Inverse() * RigidTransform{slab.tilt, Eigen::Vector3d::Zero()};
  }
  auto margin_of = [&](size_t bi, const Eigen::Vector3d& y, int64_t k) {
    const PlacedBone& p = placed[bi];
    const double offset = options.boundary_jitter_mm * jitter(slab.tilt * y) +
                          slice_offset[static_cast<size_t>(k)] + p.threshold_offset;
    return p.shape->sdf.Sample(to_ref[bi] * y) + p.shape->cortex_mm + offset;
  };
  std::vector<int> owner_of_label(256, -1);
  for (size_t bi = 0; bi < placed.size(); ++bi)
    owner_of_label[Index(placed[bi].bone) + 1] = static_cast<int>(bi);
  for (size_t bi = 0; bi < placed.size(); ++bi) {
    const PlacedBone& p = placed[bi];
    const uint8_t label = static_cast<uint8_t>(Index(p.bone) + 1);
    ForVoxelsInBox(
        slab, hs, ns, p.box_lo, p.box_hi,
        [&](int64_t i, int64_t j, int64_t k, const Eigen::Vector3d& y) {
          if (k >= p.slab_k0 && k < p.slab_k1) return;
          const double m = margin_of(bi, y, k);
          if (m >= 0) return;
          uint8_t& slot = scan.labels[static_cast<size_t>(i + ns[0] * (j + ns[1] * k))];
          // Where two bones touch, the voxel goes to the one it lies deeper in.
          if (slot != 0 && margin_of(static_cast<size_t>(owner_of_label[slot]), y, k) <= m) return;
          slot = label;
        });
  }
  for (uint8_t v : scan.labels) {
    if (v) ++scan.voxel_counts[v - 1];
  }

  if (options.image) {
    const std::vector<float> acq = AcquireImage(slab, ha, na, placed, options, rng);
    scan.image = Interpolate(acq, na, ha, ns, hs);
  }
  return scan;
}

}  // namespace handkin
