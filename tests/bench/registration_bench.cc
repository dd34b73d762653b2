// Registration benchmark on the phantom hand: time per bone pair, whole-hand time, accuracy
// against the truth, the repeatability table, and - in the same run, on the same point
// clouds - Open3D 0.16's FPFH + RANSAC + point-to-plane ICP where Open3D is installed.
//
//   registration_bench [--phantom DIR] [--postures N] [--open3d-postures K]
//                      [--open3d-voxel MM] [--threads T]
//
// Without --phantom a phantom of N postures (default 50) is generated in a temporary
// directory first (not timed).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/registration/repeatability.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/bench/bench_settings.h"

#ifdef HANDKIN_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#endif

namespace handkin {
namespace {

using bench::ApplyPhantomSettings;
using bench::ForEachSetting;
using bench::Machine;
using bench::Now;

struct Errors {
  std::vector<double> rot_deg, trans_mm;
  int wrong_unflagged = 0;  // off by > 5 deg and reported as fine
  int wrong = 0;            // off by > 5 deg
  int flips = 0;            // off by > 90 deg

  void Add(double r, double t, bool flagged) {
    rot_deg.push_back(r);
    trans_mm.push_back(t);
    if (r > 5) {
      ++wrong;
      wrong_unflagged += !flagged;
    }
    flips += r > 90;
  }
};

#ifdef HANDKIN_HAVE_OPEN3D
// Open3D's global registration tutorial pipeline at a voxel size suited to bones.
RigidTransform Open3dRegister(const BonePoints& x, const BonePoints& y, double voxel) {
  namespace o3g = open3d::geometry;
  namespace o3r = open3d::pipelines::registration;
  auto cloud = [](const BonePoints& p) {
    auto c = std::make_shared<o3g::PointCloud>(p.points);
    return c;
  };
  auto prepare = [&](const std::shared_ptr<o3g::PointCloud>& c) {
    auto down = c->VoxelDownSample(voxel);
    down->EstimateNormals(o3g::KDTreeSearchParamHybrid(2 * voxel, 30));
    auto fpfh = o3r::ComputeFPFHFeature(*down, o3g::KDTreeSearchParamHybrid(5 * voxel, 100));
    return std::make_pair(down, fpfh);
  };
  auto source = cloud(x), target = cloud(y);
  auto [sd, sf] = prepare(source);
  auto [td, tf] = prepare(target);
  const double distance = 1.5 * voxel;
  o3r::CorrespondenceCheckerBasedOnEdgeLength edge(0.9);
  o3r::CorrespondenceCheckerBasedOnDistance dist(distance);
  const auto ransac = o3r::RegistrationRANSACBasedOnFeatureMatching(
      *sd, *td, *sf, *tf, true, distance, o3r::TransformationEstimationPointToPoint(false), 3,
      {std::cref<o3r::CorrespondenceChecker>(edge), std::cref<o3r::CorrespondenceChecker>(dist)},
      o3r::RANSACConvergenceCriteria(100000, 0.999));
  source->EstimateNormals(o3g::KDTreeSearchParamHybrid(2 * voxel, 30));
  target->EstimateNormals(o3g::KDTreeSearchParamHybrid(2 * voxel, 30));
  const auto icp = o3r::RegistrationICP(*source, *target, 0.4 * voxel, ransac.transformation_,
                                        o3r::TransformationEstimationPointToPlane());
  RigidTransform m;
  m.rotation = icp.transformation_.topLeftCorner<3, 3>();
  m.translation = icp.transformation_.topRightCorner<3, 1>();
  return m;
}
#endif

int Main(int argc, char** argv) {
  std::string dir;
  int postures = 50, open3d_postures = 10, threads = 0;
  double open3d_voxel = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool known = a == "--phantom" || a == "--postures" || a == "--open3d-postures" ||
                       a == "--threads" || a == "--open3d-voxel";
    if (!known || i + 1 >= argc) {
      const bool help = a == "--help" || a == "-h";
      std::fprintf(help ? stdout : stderr,
                   "usage: registration_bench [--phantom DIR] [--postures N] "
                   "[--open3d-postures K] [--open3d-voxel MM] [--threads T]\n");
      return help ? 0 : 2;
    }
    const char* v = argv[++i];
    if (a == "--phantom") {
      dir = v;
      continue;
    }
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    const bool whole = a != "--open3d-voxel";
    if (end == v || *end != '\0' || !(x >= (a == "--postures" ? 1 : 0)) || x > 10000 ||
        (whole && x != std::floor(x)) || (!whole && !(x > 0))) {
      std::fprintf(stderr, "%s %s: %s\n", a.c_str(), v,
                   whole ? "a whole number from 0 to 10000 is needed (postures at least 1)"
                         : "a positive voxel size (mm) up to 10000 is needed");
      return 2;
    }
    if (a == "--postures") postures = static_cast<int>(x);
    if (a == "--open3d-postures") open3d_postures = static_cast<int>(x);
    if (a == "--threads") threads = static_cast<int>(x);
    if (a == "--open3d-voxel") open3d_voxel = x;
  }
  // Settings first: a typo is refused before a phantom is generated.
  RegistrationOptions options;
  // Experiments: HANDKIN_BENCH_SET="stop=10,max_x=400,icp_points=2500" overrides options.
  // A whole-number setting given a fraction is rounded to the nearest.
  auto whole = [](int& field) {
    return [&field](double v) { field = static_cast<int>(std::lround(v)); };
  };
  auto real = [](double& field) { return [&field](double v) { field = v; }; };
  ClusteringOptions& cl = options.clustering;
  IcpOptions& icp = options.icp;
  const bench::SettingTable table{
      {"stop", whole(cl.stop_count)},
      {"max_x", whole(cl.max_x_triples)},
      {"icp_points", whole(icp.max_source_points)},
      {"icp_iter", whole(icp.max_iterations)},
      {"subsample", whole(options.subsample)},
      {"table_shapes", whole(cl.table_shapes)},
      {"shapes", whole(cl.shapes)},
      {"matches", whole(cl.max_matches_per_lookup)},
      {"keep", real(icp.keep_fraction)},
      {"robust", real(icp.robust_width)},
      {"pair", real(icp.max_pair_distance_mm)},
      {"neighbours", whole(icp.normal_neighbours)},
      {"side_tol", real(cl.side_tolerance_mm)},
      {"fit_tol", real(cl.fit_tolerance_mm)},
      {"t_bw", real(cl.translation_bandwidth_mm)},
      {"r_bw", real(cl.rotation_bandwidth)},
      {"min_share", real(cl.min_side_share)},
      {"max_share", real(cl.max_side_share)},
  };
  if (!bench::ApplySettings("HANDKIN_BENCH_SET", table)) return 2;
  if (std::string why; !options.IsValid(&why)) {
    std::fprintf(stderr, "HANDKIN_BENCH_SET: %s\n", why.c_str());
    return 2;
  }
  ThreadPool pool(threads);
  std::filesystem::path tmp;
  if (dir.empty()) {
    tmp = std::filesystem::temp_directory_path() / fmt::format("handkin-bench-{}", ::getpid());
    dir = tmp.string();
    PhantomOptions p;
    p.postures.count = postures;
    ApplyPhantomSettings(p);  // HANDKIN_BENCH_PHANTOM: experiments (bench_settings.h)
    std::fprintf(stderr, "generating a %d-posture phantom in %s ...\n", postures, dir.c_str());
    auto t = WritePhantom(p, dir, pool, NoProgress());
    if (!t.ok()) {
      std::fprintf(stderr, "%s\n", t.status().ToString().c_str());
      return 1;
    }
  }
  const PhantomTruth truth = *ReadPhantomTruth(dir + "/truth.json");
  postures = std::min<int>(postures, static_cast<int>(truth.postures.size()) - 1);

  double t_points = 0;
  auto points_of = [&](const TruthPosture& tp) {
    const double t0 = Now();
    const LabelVolume labels = *ReadLabelVolume(dir + "/" + tp.labels_file);
    const GreyVolume image = *ReadGreyVolume(dir + "/" + tp.image_file);
    // HANDKIN_BENCH_POINTS=mask: the label map's boundary alone, without the image.
    const char* source = std::getenv("HANDKIN_BENCH_POINTS");
    const bool mask_only = source && std::string(source) == "mask";
    PointExtractionOptions po;
    if (const char* v = std::getenv("HANDKIN_BENCH_BRIGHT")) po.min_bright_share = std::atof(v);
    if (const char* v = std::getenv("HANDKIN_BENCH_CONTRAST")) po.min_edge_contrast = std::atof(v);
    if (const char* v = std::getenv("HANDKIN_BENCH_REACH")) po.image_edge_reach_mm = std::atof(v);
    if (const char* v = std::getenv("HANDKIN_BENCH_MINPTS")) po.min_points = std::atoi(v);
    if (const char* v = std::getenv("HANDKIN_BENCH_EDGE")) po.edge_sample_spacing_mm = std::atof(v);
    auto p = *ExtractBonePoints(labels, mask_only ? nullptr : &image, {}, po, pool);
    t_points += Now() - t0;
    return p;
  };
  std::vector<BonePoints> ref_points = points_of(truth.postures[0]);
  std::vector<ReferenceBone> reference;
  for (const BonePoints& b : ref_points) reference.push_back(PrepareReferenceBone(b, options));

  // Per bone pair on one core: the bones of the first three postures, serially.
  std::vector<BonePoints> first = points_of(truth.postures[1]);
  double t_serial = 0;
  int serial_pairs = 0;
  for (int i = 1; i <= std::min(3, postures); ++i) {
    const std::vector<BonePoints> pts = i == 1 ? first : points_of(truth.postures[i]);
    for (size_t b = 0; b < reference.size(); ++b) {
      const double t0 = Now();
      (void)RegisterBone(reference[b], pts[b], truth.postures[i].name, options, Serial());
      t_serial += Now() - t0;
      ++serial_pairs;
    }
  }
  const double per_pair = t_serial / serial_pairs;

  // The whole hand on all cores.
  Errors ours, ours_clustered;
  std::vector<BonePoseEstimate> all;
  double t_register = 0;
  std::vector<std::vector<BonePoints>> kept_points;
  for (int i = 1; i <= postures; ++i) {
    const TruthPosture& tp = truth.postures[i];
    std::vector<BonePoints> pts = i == 1 ? first : points_of(tp);
    const double t0 = Now();
    auto poses = RegisterPosture(reference, pts, tp.name, options, pool);
    t_register += Now() - t0;
    for (auto& e : poses) {
      const RigidTransform& t = tp.poses[Index(e.bone)];
      const double c =
          (e.motion.CentroidDisplacement(e.centroid) - t.CentroidDisplacement(e.centroid)).norm();
      if (e.status != PoseStatus::kDiscarded) {
        const double err = RadToDeg(AngDist(e.motion.rotation, t.rotation));
        if (err > 5 && e.status == PoseStatus::kOk) {
          std::fprintf(stderr,
                       "not flagged: %s %s off by %.2f deg (clusters %zu, largest %d, second %d, "
                       "sigma_r %.2f deg)\n",
                       e.posture.c_str(), std::string(NameOf(e.bone)).c_str(), err,
                       e.clusters.size(), e.clusters[0].size,
                       e.clusters.size() > 1 ? e.clusters[1].size : 0, RadToDeg(e.sigma_r));
        }
        if (std::getenv("HANDKIN_BENCH_DUMP")) {
          // The error's twist about the bone's long axis, and what is left of it.
          Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
          for (const ReferenceBone& r : reference)
            if (r.points.bone == e.bone) axis = r.long_axis;
          const Eigen::Quaterniond q(t.rotation.transpose() * e.motion.rotation);
          const double twist = RadToDeg(2.0 * std::atan2(q.vec().dot(axis), q.w()));
          std::string flags;
          for (const auto& f : e.flags) flags += f + " ";
          // The floor: the same refinement started at the true motion.
          double floor_err = NAN;
          size_t n_ref = 0, n_post = 0;
          for (size_t k = 0; k < reference.size(); ++k) {
            if (reference[k].points.bone != e.bone) continue;
            for (const BonePoints& y : pts) {
              if (y.bone != e.bone) continue;
              n_ref = reference[k].points.points.size();
              n_post = y.points.size();
              const IcpTarget target(y.points, options.icp.normal_neighbours);
              const IcpResult f = target.Refine(reference[k].points.points, t, options.icp);
              floor_err = RadToDeg(AngDist(f.motion.rotation, t.rotation));
            }
          }
          std::fprintf(
              stderr, "DUMP,%s,%s,%.3f,twist %.3f,floor %.3f,pts %zu %zu,%d,%.3f,%.3f,%.3f,%s,%s\n",
              e.posture.c_str(), std::string(NameOf(e.bone)).c_str(), err, twist, floor_err, n_ref,
              n_post, e.chosen_cluster >= 0 ? e.clusters[e.chosen_cluster].size : 0,
              RadToDeg(e.sigma_r),
              e.refinement
                  ? RadToDeg(AngDist(e.refinement->motion.rotation, e.clustered_motion.rotation))
                  : 0.0,
              e.refinement ? e.refinement->rms_mm : 0.0, std::string(NameOf(e.status)).c_str(),
              flags.c_str());
        }
        ours.Add(err, c, e.status != PoseStatus::kOk);
        ours_clustered.Add(RadToDeg(AngDist(e.clustered_motion.rotation, t.rotation)),
                           (e.clustered_motion.CentroidDisplacement(e.centroid) -
                            t.CentroidDisplacement(e.centroid))
                               .norm(),
                           e.status != PoseStatus::kOk);
      }
      all.push_back(std::move(e));
    }
    if (i <= open3d_postures) kept_points.push_back(std::move(pts));
  }
  // Per bone class, and how well each flag predicts an error over 2 degrees.
  struct ClassFigures {
    std::vector<double> rot_deg;
    int no_estimate = 0, flagged = 0, wrong_unflagged = 0;
  };
  std::map<std::string, ClassFigures> classes;
  struct FlagFigures {
    int count = 0, over2 = 0;
  };
  std::map<std::string, FlagFigures> flag_precision;
  int flagged_over2 = 0, ok_over2 = 0, ok_count = 0;
  auto class_of = [](Bone b) { return std::string(NameOf(InfoOf(b).kind)); };
  {
    size_t i = 0;
    for (int p = 1; p <= postures; ++p) {
      const TruthPosture& tp = truth.postures[p];
      for (; i < all.size() && all[i].posture == tp.name; ++i) {
        const BonePoseEstimate& e = all[i];
        ClassFigures& c = classes[class_of(e.bone)];
        if (e.status == PoseStatus::kDiscarded) {
          ++c.no_estimate;
          continue;
        }
        const double err = RadToDeg(AngDist(e.motion.rotation, tp.poses[Index(e.bone)].rotation));
        c.rot_deg.push_back(err);
        const bool flagged = e.status != PoseStatus::kOk;
        c.flagged += flagged;
        c.wrong_unflagged += err > 5 && !flagged;
        for (const auto& f : e.flags) {
          ++flag_precision[f].count;
          flag_precision[f].over2 += err > 2;
        }
        if (flagged) {
          flagged_over2 += err > 2;
        } else {
          ++ok_count;
          ok_over2 += err > 2;
        }
      }
    }
  }
  const int pairs = static_cast<int>(all.size());
  int flagged = 0, discarded = 0;
  std::map<std::string, int> flag_counts;
  for (const auto& e : all) {
    flagged += e.status == PoseStatus::kFlagged;
    discarded += e.status == PoseStatus::kDiscarded;
    for (const auto& f : e.flags) ++flag_counts[f];
  }

  std::printf("\nregistration on the phantom: %d postures x %zu bones, %d repeats each (%s)\n",
              postures, reference.size(), options.repeats, Machine().c_str());
  std::printf("%-52s %12s %12s %8s  %s\n", "figure", "handkin", "Open3D", "ratio", "target");
  auto row = [](const std::string& f, double a, double b, const std::string& target) {
    std::printf("%-52s %12.3f %12s %8s  %s\n", f.c_str(), a,
                std::isnan(b) ? "-" : fmt::format("{:.3f}", b).c_str(),
                std::isnan(b) ? "-" : fmt::format("{:.2f}", a / b).c_str(), target.c_str());
  };

  Errors peer;
  double t_peer = NAN;
#ifdef HANDKIN_HAVE_OPEN3D
  {
    double t = 0;
    for (size_t p = 0; p < kept_points.size(); ++p) {
      const TruthPosture& tp = truth.postures[p + 1];
      for (size_t b = 0; b < reference.size(); ++b) {
        const double t0 = Now();
        const RigidTransform m =
            Open3dRegister(reference[b].points, kept_points[p][b], open3d_voxel);
        t += Now() - t0;
        const RigidTransform& tm = tp.poses[Index(reference[b].points.bone)];
        const Eigen::Vector3d c = reference[b].points.centroid;
        peer.Add(RadToDeg(AngDist(m.rotation, tm.rotation)),
                 (m.CentroidDisplacement(c) - tm.CentroidDisplacement(c)).norm(), false);
      }
    }
    t_peer = t / static_cast<double>(peer.rot_deg.size());
  }
#endif
  row("time per bone pair, 1 core, 100 repeats (s)", per_pair, t_peer,
      "<= 0.6 s, < Open3D's one estimate");
  row(fmt::format("whole hand, {} postures x 19 bones, all cores (s)", postures), t_register, NAN,
      postures == 50 ? "<= 300 s" : "(50 postures: <= 300 s)");
  row("  extrapolated to 50 postures (s)", t_register * 50.0 / postures, NAN, "<= 300 s");
  row("point extraction, all postures (s)", t_points, NAN, "");
  row("rotation error median (deg)", Percentile(ours.rot_deg, 0.5), Percentile(peer.rot_deg, 0.5),
      "<= 0.3");
  row("rotation error 90th percentile (deg)", Percentile(ours.rot_deg, 0.9),
      Percentile(peer.rot_deg, 0.9), "<= 1.5");
  row("centroid error median (mm)", Percentile(ours.trans_mm, 0.5), Percentile(peer.trans_mm, 0.5),
      "<= 0.1");
  row("poses off by > 5 deg", ours.wrong, peer.rot_deg.empty() ? NAN : peer.wrong, "");
  row("  of which not flagged (Open3D flags nothing)", ours.wrong_unflagged,
      peer.rot_deg.empty() ? NAN : peer.wrong, "0");
  row("poses off by > 90 deg (flips)", ours.flips, peer.rot_deg.empty() ? NAN : peer.flips, "");
  row("clusters only, before ICP: rotation median (deg)", Percentile(ours_clustered.rot_deg, 0.5),
      NAN, "");
  row("clusters only, before ICP: rotation p90 (deg)", Percentile(ours_clustered.rot_deg, 0.9), NAN,
      "");
  std::string flags_text;
  for (const auto& [f, n] : flag_counts) flags_text += fmt::format(" {} {}", f, n);
  std::printf("flags:%s\n", flags_text.c_str());
  std::printf(
      "poses: %d, flagged %d, discarded %d; Open3D compared on %zu pairs (%zu postures), voxel "
      "%.2f mm\n",
      pairs, flagged, discarded, peer.rot_deg.size(), kept_points.size(), open3d_voxel);

  std::printf("\nper bone class (%s grid)\n",
              truth.voxel_mm.isApprox(Eigen::Vector3d::Constant(truth.voxel_mm.x()))
                  ? fmt::format("{:.2f} mm", truth.voxel_mm.x()).c_str()
                  : fmt::format("{:.2f} x {:.2f} x {:.2f} mm", truth.voxel_mm.x(),
                                truth.voxel_mm.y(), truth.voxel_mm.z())
                        .c_str());
  std::printf("%-12s %6s %8s %8s %8s %10s %14s\n", "class", "poses", "median", "p90", "flagged",
              "no pose", "> 5 deg, ok");
  for (const auto& [name, c] : classes) {
    std::printf("%-12s %6zu %8.3f %8.3f %8d %10d %14d\n", name.c_str(), c.rot_deg.size(),
                Percentile(c.rot_deg, 0.5), Percentile(c.rot_deg, 0.9), c.flagged, c.no_estimate,
                c.wrong_unflagged);
  }
  std::printf("\nflag precision: share of flagged poses off by more than 2 deg\n");
  for (const auto& [f, n] : flag_precision) {
    std::printf("  %-28s %4d poses, %4d over 2 deg (%.0f %%)\n", f.c_str(), n.count, n.over2,
                100.0 * n.over2 / std::max(1, n.count));
  }
  std::printf(
      "  any flag: %d of %d over 2 deg; unflagged: %d of %d over 2 deg; flagged %.1f %% of poses\n",
      flagged_over2, flagged, ok_over2, ok_count, 100.0 * flagged / std::max(1, pairs));
  std::printf(
      "\nrepeatability (Table I): sigma_r (deg) and sigma_t (mm), min / max / mean over "
      "postures\n");
  std::printf("%-5s %6s %6s %6s   %6s %6s %6s\n", "bone", "r min", "r max", "r mean", "t min",
              "t max", "t mean");
  for (const auto& r : RepeatabilityTable(all)) {
    std::printf("%-5s %6.2f %6.2f %6.2f   %6.3f %6.3f %6.3f\n",
                r.bone ? std::string(NameOf(*r.bone)).c_str() : "all", r.sigma_r_min, r.sigma_r_max,
                r.sigma_r_mean, r.sigma_t_min, r.sigma_t_max, r.sigma_t_mean);
  }
  std::printf(
      "paper's Table I, all bones: sigma_r 0.1 / 23.7 / 2.9 deg, sigma_t 0.0 / 0.5 / 0.1 mm\n");
  if (!tmp.empty()) std::filesystem::remove_all(tmp);
  return 0;
}

}  // namespace
}  // namespace handkin

int main(int argc, char** argv) {
  return handkin::Main(argc, argv);
}
