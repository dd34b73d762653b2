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

// The share of a voxel's signal from the inside of a boundary at signed distance d (inside
// negative), for a Gaussian point-spread function of width sigma: what an MRI voxel near a
// locally flat boundary records. Unlike a linear ramp it does not depend on how the voxel
// grid happens to lie against the boundary.
double Inside(double d, double sigma) {
  return 0.5 * std::erfc(d / (std::sqrt(2.0) * sigma));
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

  Grid GridWith(const Eigen::Vector3d& h, std::array<int64_t, 3> dims) const {
    Grid g;
    g.dims = dims;
    g.index_to_scanner.setIdentity();
    g.index_to_scanner.topLeftCorner<3, 3>() = tilt * h.asDiagonal();
    g.index_to_scanner.topRightCorner<3, 1>() = tilt * (lo + 0.5 * h);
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
void ForVoxelsInBox(const Slab& slab, const Eigen::Vector3d& h, const std::array<int64_t, 3>& dims,
                    const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) {
  std::array<int64_t, 3> a, b;
  for (int d = 0; d < 3; ++d) {
    a[d] =
        std::max<int64_t>(0, static_cast<int64_t>(std::floor((lo[d] - slab.lo[d]) / h[d] - 0.5)));
    b[d] = std::min<int64_t>(dims[d] - 1,
                             static_cast<int64_t>(std::ceil((hi[d] - slab.lo[d]) / h[d] - 0.5)));
  }
  for (int64_t k = a[2]; k <= b[2]; ++k) {
    for (int64_t j = a[1]; j <= b[1]; ++j) {
      for (int64_t i = a[0]; i <= b[0]; ++i) {
        const Eigen::Vector3d y =
            slab.lo + h.cwiseProduct(Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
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
std::vector<float> AcquireImage(const Slab& slab, const Eigen::Vector3d& h,
                                const std::array<int64_t, 3>& dims,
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
  // One width for every boundary: on anisotropic grids the voxels' geometric mean (the
  // interpolation to the segmentation grid adds the rest of the anisotropy).
  const double psf = options.psf_sigma_factor * std::cbrt(h.prod());
  std::vector<RigidTransform> to_ref(placed.size());
  for (size_t bi = 0; bi < placed.size(); ++bi) to_ref[bi] = placed[bi].pose.Inverse();

  std::vector<float> image(n);
  const Eigen::Vector3d x_step = slab.tilt.col(0) * h.x();
  for (int64_t k = 0; k < dims[2]; ++k) {
    for (int64_t j = 0; j < dims[1]; ++j) {
      const Eigen::Vector3d x_row =
          slab.tilt * (slab.lo + h.cwiseProduct(Eigen::Vector3d(0.5, j + 0.5, k + 0.5)));
      for (int64_t i = 0; i < dims[0]; ++i) {
        const int64_t v = linear(i, j, k);
        const Eigen::Vector3d x = x_row + static_cast<double>(i) * x_step;
        double signal = 0.0;
        const bool in_hand = skin_d[v] < 3 * psf || owner[v] != 0xFF;
        if (skin_d[v] < 3 * psf) {
          double soft = kSoftTissue * (1.0 + 0.15 * soft_variation(x));
          soft += (kFat - soft) * Clamp01((skin_d[v] + 2.5) / 1.0);  // subcutaneous fat
          soft += (kTendon - soft) * Inside(tendon_d[v], psf);
          signal = soft * Inside(skin_d[v], psf);
        }
        if (owner[v] != 0xFF) {
          const PlacedBone& p = placed[owner[v]];
          const double d = bone_d[v];
          const double f_bone = Inside(d, psf);
          const double f_marrow = Inside(d + p.shape->cortex_mm, psf);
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

// Interpolation of the acquisition image onto the segmentation grid, as the scanner's
// zero-filling or the lab's software does: separable Catmull-Rom cubic, which, unlike
// trilinear interpolation, keeps edges where they are wherever they fall between samples.
struct CubicTaps {
  std::array<int64_t, 4> index;
  std::array<float, 4> weight;
};

std::vector<CubicTaps> TapsFor(int64_t n_out, double h_out, int64_t n_in, double h_in) {
  std::vector<CubicTaps> taps(static_cast<size_t>(n_out));
  for (int64_t s = 0; s < n_out; ++s) {
    const double u = (s + 0.5) * h_out / h_in - 0.5;
    const int64_t i0 = static_cast<int64_t>(std::floor(u));
    const double t = u - static_cast<double>(i0);
    const double w[4] = {((-0.5 * t + 1.0) * t - 0.5) * t, (1.5 * t - 2.5) * t * t + 1.0,
                         ((-1.5 * t + 2.0) * t + 0.5) * t, (0.5 * t - 0.5) * t * t};
    for (int k = 0; k < 4; ++k) {
      taps[s].index[k] = std::clamp<int64_t>(i0 - 1 + k, 0, n_in - 1);
      taps[s].weight[k] = static_cast<float>(w[k]);
    }
  }
  return taps;
}

std::vector<int16_t> Interpolate(const std::vector<float>& acq, const std::array<int64_t, 3>& na,
                                 const Eigen::Vector3d& ha, const std::array<int64_t, 3>& ns,
                                 const Eigen::Vector3d& hs) {
  // Along x, then y, then z; each pass keeps the other axes' sizes.
  const auto tx = TapsFor(ns[0], hs[0], na[0], ha[0]), ty = TapsFor(ns[1], hs[1], na[1], ha[1]),
             tz = TapsFor(ns[2], hs[2], na[2], ha[2]);
  std::vector<float> a(static_cast<size_t>(ns[0] * na[1] * na[2]));
  for (int64_t k = 0; k < na[2]; ++k) {
    for (int64_t j = 0; j < na[1]; ++j) {
      const float* in = &acq[static_cast<size_t>(na[0] * (j + na[1] * k))];
      float* out = &a[static_cast<size_t>(ns[0] * (j + na[1] * k))];
      for (int64_t i = 0; i < ns[0]; ++i) {
        const CubicTaps& t = tx[i];
        out[i] = t.weight[0] * in[t.index[0]] + t.weight[1] * in[t.index[1]] +
                 t.weight[2] * in[t.index[2]] + t.weight[3] * in[t.index[3]];
      }
    }
  }
  std::vector<float> b(static_cast<size_t>(ns[0] * ns[1] * na[2]));
  for (int64_t k = 0; k < na[2]; ++k) {
    for (int64_t j = 0; j < ns[1]; ++j) {
      const CubicTaps& t = ty[j];
      float* out = &b[static_cast<size_t>(ns[0] * (j + ns[1] * k))];
      for (int64_t i = 0; i < ns[0]; ++i) {
        float v = 0;
        for (int q = 0; q < 4; ++q)
          v += t.weight[q] * a[static_cast<size_t>(i + ns[0] * (t.index[q] + na[1] * k))];
        out[i] = v;
      }
    }
  }
  std::vector<int16_t> out(static_cast<size_t>(ns[0] * ns[1] * ns[2]));
  for (int64_t k = 0; k < ns[2]; ++k) {
    const CubicTaps& t = tz[k];
    for (int64_t j = 0; j < ns[1]; ++j) {
      int16_t* o = &out[static_cast<size_t>(ns[0] * (j + ns[1] * k))];
      for (int64_t i = 0; i < ns[0]; ++i) {
        float v = 0;
        for (int q = 0; q < 4; ++q)
          v += t.weight[q] * b[static_cast<size_t>(i + ns[0] * (j + ns[1] * t.index[q]))];
        o[i] = static_cast<int16_t>(std::clamp(v + 0.5f, 0.0f, 32767.0f));
      }
    }
  }
  return out;
}

}  // namespace

bool ScanOptions::IsValid(std::string* why) const {
  for (int d = 0; d < 3; ++d) {
    if (!(voxel_mm[d] >= 0.1 && voxel_mm[d] <= 5.0)) {
      *why = fmt::format("voxel size {} mm must lie in [0.1, 5]", voxel_mm[d]);
      return false;
    }
    if (!(acquisition_voxel_mm[d] >= voxel_mm[d] && acquisition_voxel_mm[d] <= 10.0)) {
      *why = fmt::format("acquisition voxel {} mm must lie between the voxel size {} mm and 10 mm",
                         acquisition_voxel_mm[d], voxel_mm[d]);
      return false;
    }
  }
  if (!(std::abs(segmentation_offset_mm) <= 2.0)) {
    *why = fmt::format("segmentation offset {} mm must lie in [-2, 2]", segmentation_offset_mm);
    return false;
  }
  if (!(psf_sigma_factor > 0 && psf_sigma_factor <= 2)) {
    *why = fmt::format("point-spread width {} voxels must lie in (0, 2]", psf_sigma_factor);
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
  const Eigen::Vector3d ha = options.acquisition_voxel_mm;
  const Eigen::Vector3d hs = options.voxel_mm;
  std::array<int64_t, 3> na, ns;
  Slab slab = slab0;
  for (int d = 0; d < 3; ++d) {
    na[d] =
        std::max<int64_t>(1, static_cast<int64_t>(std::ceil((slab0.hi[d] - slab0.lo[d]) / ha[d])));
    slab.hi[d] = slab.lo[d] + na[d] * ha[d];
    ns[d] = std::max<int64_t>(1, std::llround(na[d] * ha[d] / hs[d]));
  }
  scan.grid = slab.GridWith(hs, ns);
  std::vector<PlacedBone> placed = PlaceBones(model, poses, bones, slab.tilt, options, rng);

  // Segmentation imperfections of this posture.
  std::vector<double> slice_offset(static_cast<size_t>(ns[2]));
  for (double& s : slice_offset) s = rng.Normal(0.0, options.slice_jitter_mm);
  const NoiseField jitter(rng.NextU64(), 2.0);
  for (PlacedBone& p : placed) {
    if (!rng.Bernoulli(options.missing_slab_probability)) continue;
    const double k_lo = (p.box_lo.z() - slab.lo.z()) / hs.z(),
                 k_hi = (p.box_hi.z() - slab.lo.z()) / hs.z();
    const double thickness = rng.Uniform(0.8, 2.5) / hs.z();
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
                          slice_offset[static_cast<size_t>(k)] + p.threshold_offset -
                          options.segmentation_offset_mm;
    return p.shape->sdf.Sample(to_ref[bi] * y) + p.shape->cortex_mm + offset;
  };
  std::vector<int> owner_of_label(256, -1);
  for (size_t bi = 0; bi < placed.size(); ++bi)
    owner_of_label[Index(placed[bi].bone) + 1] = static_cast<int>(bi);
  for (size_t bi = 0; bi < placed.size(); ++bi) {
    const PlacedBone& p = placed[bi];
    const uint8_t label = static_cast<uint8_t>(Index(p.bone) + 1);
    // A generous segmentation may reach past the bone's surface.
    const double grow = std::max(0.0, options.segmentation_offset_mm) + 1.0;
    ForVoxelsInBox(
        slab, hs, ns, p.box_lo.array() - grow, p.box_hi.array() + grow,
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
