// Registration straight into unsegmented images (issue 18) on the phantom, beside the
// registration of fully segmented postures on the same scans: accuracy per bone class against
// the truth, flags, Dice of the propagated label maps, whole-hand time, and the joint model
// fitted from either set of poses, axis by axis.
//
//   image_registration_bench [--phantom DIR] [--postures N] [--threads T] [--no-fit]
//                            [--no-segmented]
//
// Without --phantom a phantom of N postures (default 50) is generated in a temporary directory
// first (not timed); HANDKIN_BENCH_PHANTOM changes it (bench_settings.h). With --phantom, its
// first N postures are used. --no-segmented skips the segmented baseline (and the fit). Only the
// reference posture's label map is read by the image path; the others' label maps serve as the
// segmented baseline and for Dice.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/pose_set_json.h"
#include "core/kinematics/joint_axes.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/registration/image_registration.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/bench/bench_settings.h"

namespace handkin {
namespace {

using bench::Now;

std::string ClassOf(Bone b) {
  return std::string(NameOf(InfoOf(b).kind));
}

struct Tally {
  std::vector<double> rot_deg, trans_mm;
  int wrong = 0, wrong_unflagged = 0, flagged = 0, discarded = 0;
  void Add(const BonePoseEstimate& e, const RigidTransform& truth) {
    if (e.status == PoseStatus::kDiscarded) {
      ++discarded;
      return;
    }
    const double r = RadToDeg(AngDist(e.motion.rotation, truth.rotation));
    rot_deg.push_back(r);
    trans_mm.push_back(
        (e.motion.CentroidDisplacement(e.centroid) - truth.CentroidDisplacement(e.centroid))
            .norm());
    flagged += e.status != PoseStatus::kOk;
    if (r > 5) {
      ++wrong;
      wrong_unflagged += e.status == PoseStatus::kOk;
    }
  }
};

void PrintTallies(const std::string& title, const std::map<std::string, Tally>& by_class) {
  fmt::print("\n{}\n", title);
  fmt::print("  {:<20} {:>6} {:>8} {:>8} {:>8} {:>9} {:>7} {:>9} {:>9}\n", "bones", "poses",
             "med deg", "p90 deg", "max deg", "med mm", ">5 deg", "unflagged", "flagged");
  const auto print_row = [](const std::string& name, const Tally& t) {
    if (t.rot_deg.empty()) return;
    fmt::print("  {:<20} {:>6} {:>8.3f} {:>8.3f} {:>8.2f} {:>9.3f} {:>7} {:>9} {:>9}\n", name,
               t.rot_deg.size(), Percentile(t.rot_deg, 0.5), Percentile(t.rot_deg, 0.9),
               *std::max_element(t.rot_deg.begin(), t.rot_deg.end()), Percentile(t.trans_mm, 0.5),
               t.wrong, t.wrong_unflagged, t.flagged);
  };
  Tally all;  // the issues' targets are over every pose
  for (const auto& [name, t] : by_class) {
    print_row(name, t);
    all.rot_deg.insert(all.rot_deg.end(), t.rot_deg.begin(), t.rot_deg.end());
    all.trans_mm.insert(all.trans_mm.end(), t.trans_mm.begin(), t.trans_mm.end());
    all.wrong += t.wrong;
    all.wrong_unflagged += t.wrong_unflagged;
    all.flagged += t.flagged;
  }
  print_row("every bone", all);
}

PoseSet PoseSetOf(const std::vector<std::vector<BonePoseEstimate>>& postures) {
  PoseSet set;
  for (const auto& poses : postures) {
    for (const BonePoseEstimate& e : poses) {
      set.Add(e.posture, e.bone,
              {e.motion, e.centroid, e.sigma_r, e.sigma_t, e.status == PoseStatus::kDiscarded});
    }
  }
  return set;
}

// The model from images against the model from segmented postures, axis by axis (the issue's
// target), beside the segmented fit's own 95 % cones and both models' distance from the model
// of the true poses.
void PrintModelComparison(const HandFit& seg, const HandFit& img, const HandFit& truth) {
  const auto a = seg.SelectedAxes(), b = img.SelectedAxes(), t = truth.SelectedAxes();
  fmt::print("\nmodel from images vs model from segmented postures (target: 1 deg / 0.5 mm)\n");
  fmt::print("  {:<6} {:>5} {:>5} {:>5} {:>10} {:>10} {:>14} {:>14}\n", "joint", "seg", "img",
             "true", "axis deg", "offset mm", "seg cone95 deg", "seg/img-true deg");
  int within = 0, compared = 0, differ = 0;
  double worst_deg = 0, worst_mm = 0;
  for (const auto& j : AllJoints()) {
    const int k = Index(j.joint);
    const std::string ta(NameOf(a[k].type)), tb(NameOf(b[k].type)), tt(NameOf(t[k].type));
    if (a[k].type != b[k].type) {
      ++differ;
      fmt::print("  {:<6} {:>5} {:>5} {:>5}   (types differ)\n", j.name, ta, tb, tt);
      continue;
    }
    const auto& cones = seg.joints[k].selected().uncertainty;
    for (size_t x = 0; x < a[k].axes.size(); ++x) {
      const auto& ax = a[k].axes[x];
      const double deg = RadToDeg(AxisAngle(ax.direction, b[k].axes[x].direction));
      const double mm = AxisOffsetNear(b[k].axes[x], ax, ax.point);
      const std::string cone =
          x < cones.size() ? fmt::format("{:.2f}", cones[x].direction_deg_95) : "-";
      const std::string vs_truth =
          t[k].type == a[k].type
              ? fmt::format("{:.2f}/{:.2f}",
                            RadToDeg(AxisAngle(ax.direction, t[k].axes[x].direction)),
                            RadToDeg(AxisAngle(b[k].axes[x].direction, t[k].axes[x].direction)))
              : "-";
      fmt::print("  {:<6} {:>5} {:>5} {:>5} {:>10.3f} {:>10.3f} {:>14} {:>14}\n",
                 x == 0 ? std::string(j.name) : "", x == 0 ? ta : "", x == 0 ? tb : "",
                 x == 0 ? tt : "", deg, mm, cone, vs_truth);
      ++compared;
      within += deg <= 1.0 && mm <= 0.5;
      worst_deg = std::max(worst_deg, deg);
      worst_mm = std::max(worst_mm, mm);
    }
  }
  fmt::print(
      "  {} of {} axes within 1 deg and 0.5 mm (worst {:.2f} deg, {:.2f} mm); {} joints "
      "chose another type\n",
      within, compared, worst_deg, worst_mm, differ);
}

int Main(int argc, char** argv) {
  int postures = 50, threads = 0;
  bool fit = true, segmented_baseline = true;
  std::string phantom;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--postures" || a == "--threads" || a == "--phantom") && i + 1 < argc) {
      const char* v = argv[++i];
      if (a == "--phantom") {
        phantom = v;
        continue;
      }
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (end == v || *end != '\0' || n < (a == "--postures" ? 1 : 0) || n > 10000) {
        std::fprintf(stderr, "%s %s: a whole number is needed (postures at least 1)\n", a.c_str(),
                     v);
        return 2;
      }
      (a == "--postures" ? postures : threads) = static_cast<int>(n);
    } else if (a == "--no-fit") {
      fit = false;
    } else if (a == "--no-segmented") {
      segmented_baseline = fit = false;
    } else {
      std::fprintf(stderr,
                   "usage: image_registration_bench [--phantom DIR] [--postures N] [--threads T] "
                   "[--no-fit] [--no-segmented]\n");
      return 2;
    }
  }
  ThreadPool pool(threads);
  const std::filesystem::path dir = !phantom.empty()
                                        ? std::filesystem::path(phantom)
                                        : std::filesystem::temp_directory_path() /
                                              fmt::format("handkin-image-bench-{}", ::getpid());
  StatusOr<PhantomTruth> written = PhantomTruth{};
  if (phantom.empty()) {
    PhantomOptions p;
    p.postures.count = postures;
    bench::ApplyPhantomSettings(p);
    std::fprintf(stderr, "generating a %d-posture phantom in %s ...\n", postures, dir.c_str());
    written = WritePhantom(p, dir.string(), pool, NoProgress());
  } else {
    written = ReadPhantomTruth((dir / "truth.json").string());
  }
  if (!written.ok()) {
    std::fprintf(stderr, "%s\n", written.status().ToString().c_str());
    return 1;
  }
  PhantomTruth& truth = *written;
  if (static_cast<int>(truth.postures.size()) > postures + 1) truth.postures.resize(postures + 1);
  postures = static_cast<int>(truth.postures.size()) - 1;
  const auto path = [&](const std::string& f) { return (dir / f).string(); };

  // The images and label maps, read before anything is timed.
  std::vector<GreyVolume> images;
  std::vector<LabelVolume> labels;
  LabelReadOptions read;
  read.require_all_bones = truth.bones.size() == AllBones().size();
  for (const TruthPosture& tp : truth.postures) {
    auto image = ReadGreyVolume(path(tp.image_file));
    auto label_map = ReadLabelVolume(path(tp.labels_file), read);  // a --bones phantom: some
    if (!image.ok() || !label_map.ok()) {
      std::fprintf(stderr, "%s: %s\n", tp.name.c_str(),
                   (!image.ok() ? image.status() : label_map.status()).ToString().c_str());
      return 1;
    }
    images.push_back(std::move(*image));
    labels.push_back(std::move(*label_map));
  }

  // Segmented: every posture's own label map and image, as today.
  ImageRegistrationOptions o;
  // Experiments: HANDKIN_BENCH_SET="candidates=6,coarse_voxel=1.0,coarse_nb=2,step=5,passes=3".
  const bench::SettingTable settings = {
      {"candidates", [&](double v) { o.search.refine_candidates = static_cast<int>(v); }},
      {"coarse_voxel", [&](double v) { o.search.coarse_voxel_mm = v; }},
      {"coarse_nb", [&](double v) { o.search.coarse_neighbourhood_mm = v; }},
      {"step", [&](double v) { o.search.swing_step_deg = v; }},
      {"passes", [&](double v) { o.passes = static_cast<int>(v); }},
      {"joint_slack", [&](double v) { o.search.joint_slack_mm = v; }},
      {"joint_weight", [&](double v) { o.search.joint_weight = v; }},
      {"nb", [&](double v) { o.search.neighbourhood_mm = v; }},
      {"joint_coarse_voxel", [&](double v) { o.search.joint_coarse_voxel_mm = v; }},
      {"joint_coarse_nb", [&](double v) { o.search.joint_coarse_neighbourhood_mm = v; }},
      {"choice_margin", [&](double v) { o.image_choice_margin = v; }},
  };
  if (!bench::ApplySettings("HANDKIN_BENCH_SET", settings)) return 2;
  double t0 = Now();
  std::vector<ReferenceBone> reference;
  std::vector<BonePoints> reference_points =
      ExtractBonePoints(labels[0], &images[0], {}, o.points, pool).value();
  for (BonePoints& b : reference_points)
    reference.push_back(PrepareReferenceBone(std::move(b), o.registration));
  std::vector<PosturePoints> segmented_points;
  for (size_t i = 1; i < truth.postures.size() && segmented_baseline; ++i) {
    segmented_points.push_back(
        {truth.postures[i].name, *ExtractBonePoints(labels[i], &images[i], {}, o.points, pool)});
  }
  const auto segmented =
      segmented_baseline ? RegisterPostures(reference, segmented_points, o.registration, pool)
                         : std::vector<std::vector<BonePoseEstimate>>(truth.postures.size() - 1);
  const double t_segmented = Now() - t0;

  // From images: the reference's label map and image, the others' images alone.
  t0 = Now();
  auto image_reference = PrepareImageReference(labels[0], images[0], o, pool);
  if (!image_reference.ok()) {
    std::fprintf(stderr, "%s\n", image_reference.status().ToString().c_str());
    return 1;
  }
  std::vector<ImagePosture> image_postures;
  for (size_t i = 1; i < truth.postures.size(); ++i)
    image_postures.push_back({truth.postures[i].name, &images[i]});
  auto results = RegisterIntoImages(*image_reference, image_postures, o, pool);
  if (!results.ok()) {
    std::fprintf(stderr, "%s\n", results.status().ToString().c_str());
    return 1;
  }
  const double t_images = Now() - t0;

  std::map<std::string, Tally> seg_tally, image_tally, search_tally;
  int mismatch = 0, mismatch_wrong = 0;  // "image-mismatch" flags, and how many are > 2 deg off
  std::map<std::string, std::vector<double>> dice_labels, dice_truth, dice_ceiling;
  std::map<Bone, std::vector<double>> dice_truth_by_bone;  // the target is per bone
  std::vector<std::vector<BonePoseEstimate>> from_images;
  for (size_t i = 1; i < truth.postures.size(); ++i) {
    const TruthPosture& tp = truth.postures[i];
    const ImagePostureResult& r = (*results)[i - 1];
    from_images.push_back(r.poses);
    for (const BonePoseEstimate& e : segmented[i - 1])
      seg_tally[ClassOf(e.bone)].Add(e, tp.poses[Index(e.bone)]);
    for (const BonePoseEstimate& e : r.poses) {
      image_tally[ClassOf(e.bone)].Add(e, tp.poses[Index(e.bone)]);
      if (HasFlag(e, "image-mismatch")) {
        ++mismatch;
        mismatch_wrong +=
            RadToDeg(AngDist(e.motion.rotation, tp.poses[Index(e.bone)].rotation)) > 2;
      }
      if (std::getenv("HANDKIN_BENCH_DUMP")) {
        const auto& s = r.searched[Index(e.bone)];
        const RigidTransform& t = tp.poses[Index(e.bone)];
        double true_ncc = 0, final_ncc = 0;
        for (const BoneTemplate& bt : image_reference->templates) {
          if (bt.bone != e.bone) continue;
          true_ncc = TemplateNcc(bt.fine, t, images[i], 2500);
          final_ncc = TemplateNcc(bt.fine, e.motion, images[i], 2500);
        }
        const auto& last = r.search.motions[Index(e.bone)];
        std::string flags;
        for (const std::string& f : e.flags) flags += f + ",";
        for (const std::string& f : e.notes) flags += f + ",";
        std::fprintf(
            stderr,
            "DUMP %s %s truth %.2f deg %.2f mm (ncc %.3f), search off %.2f deg, last search "
            "off %.2f deg ncc %.3f, registered off %.2f deg %s final ncc %.3f %s\n",
            tp.name.c_str(), std::string(NameOf(e.bone)).c_str(),
            RadToDeg(RotationAngle(t.rotation)), t.CentroidDisplacement(e.centroid).norm(),
            true_ncc, s ? RadToDeg(AngDist(s->rotation, t.rotation)) : -1.0,
            last ? RadToDeg(AngDist(last->rotation, t.rotation)) : -1.0,
            r.search.ncc[Index(e.bone)], RadToDeg(AngDist(e.motion.rotation, t.rotation)),
            std::string(NameOf(e.status)).c_str(), final_ncc, flags.c_str());
      }
      if (const auto& s = r.searched[Index(e.bone)]) {
        BonePoseEstimate searched = e;
        searched.motion = *s;
        searched.status = PoseStatus::kOk;
        search_tally[ClassOf(e.bone)].Add(searched, tp.poses[Index(e.bone)]);
      }
    }
    // Dice against the posture's own (simulated manual) segmentation, against the reference
    // carried by the true poses, and between those two: what no registration can beat.
    BoneMotions true_motions;
    for (const BonePoseEstimate& e : r.poses) true_motions[Index(e.bone)] = tp.poses[Index(e.bone)];
    const LabelVolume by_truth = PropagateLabels(labels[0], true_motions, images[i].grid, pool);
    const auto d_labels = DiceByBone(r.propagated, labels[i]);
    const auto d_truth = DiceByBone(r.propagated, by_truth);
    const auto d_ceiling = DiceByBone(by_truth, labels[i]);
    for (const auto& b : AllBones()) {
      const int k = Index(b.bone);
      if (d_labels[k]) dice_labels[ClassOf(b.bone)].push_back(*d_labels[k]);
      if (d_truth[k]) dice_truth[ClassOf(b.bone)].push_back(*d_truth[k]);
      if (d_truth[k]) dice_truth_by_bone[b.bone].push_back(*d_truth[k]);
      if (d_ceiling[k]) dice_ceiling[ClassOf(b.bone)].push_back(*d_ceiling[k]);
    }
  }

  fmt::print("image registration benchmark: {} postures, {}, {}\n", postures, bench::Machine(),
             images[1].grid.Describe());
  fmt::print(
      "whole hand, {} postures: segmented {:.1f} s (points and registration), from images "
      "{:.1f} s (target <= 600 s for 50)\n",
      postures, t_segmented, t_images);
  PrintTallies("segmented postures (every posture's label map)", seg_tally);
  PrintTallies("from images: the first NCC search alone", search_tally);
  PrintTallies("from images (targets: median <= 0.5, p90 <= 2, no unflagged > 5 deg)", image_tally);
  fmt::print("  image-mismatch flags: {}, of them off by > 2 deg: {}\n", mismatch, mismatch_wrong);
  fmt::print("\nDice of the propagated label maps (targets: >= 0.90, distal >= 0.80)\n");
  fmt::print("  {:<20} {:>22} {:>22} {:>22}\n", "bones", "vs posture's labels", "vs truth-carried",
             "ceiling (truth vs labels)");
  for (const auto& [name, d] : dice_labels) {
    auto fmtd = [](const std::vector<double>& v) {
      return fmt::format("{:.3f} (min {:.3f})", Mean(v), *std::min_element(v.begin(), v.end()));
    };
    fmt::print("  {:<20} {:>22} {:>22} {:>22}\n", name, fmtd(d), fmtd(dice_truth[name]),
               fmtd(dice_ceiling[name]));
  }
  std::map<std::string, std::pair<double, Bone>> lowest;  // per class: the lowest bone mean
  for (const auto& [bone, d] : dice_truth_by_bone) {
    auto [it, added] = lowest.try_emplace(ClassOf(bone), Mean(d), bone);
    if (!added && Mean(d) < it->second.first) it->second = {Mean(d), bone};
  }
  fmt::print("  lowest bone's mean vs truth-carried:");
  for (const auto& [name, m] : lowest) fmt::print(" {} {:.3f}", NameOf(m.second), m.first);
  fmt::print("\n");

  if (fit) {
    // The same fit of three pose sets: the segmented postures', the image path's, and the true
    // poses (with the segmented poses' confidences, so only the poses differ). The segmented
    // fit's 95 % cones say how far its own axes move when the postures are resampled.
    // HANDKIN_BENCH_FIT="weights=0" fits every posture with the same weight.
    HandFitOptions fo;
    if (!bench::ApplySettings("HANDKIN_BENCH_FIT",
                              {{"weights", [&](double v) { fo.weights.use_weights = v != 0; }}}))
      return 2;
    // A pose the segmented run discarded stays so: its sigmas are no confidence.
    std::vector<std::vector<BonePoseEstimate>> true_poses = segmented;
    for (size_t i = 1; i < truth.postures.size(); ++i) {
      for (BonePoseEstimate& e : true_poses[i - 1]) {
        e.motion = truth.postures[i].poses[Index(e.bone)];
        if (e.status != PoseStatus::kDiscarded) e.status = PoseStatus::kOk;
      }
    }
    const PoseSet seg_set = PoseSetOf(segmented), image_set = PoseSetOf(from_images),
                  truth_set = PoseSetOf(true_poses);
    // HANDKIN_BENCH_POSES=DIR writes the three pose sets there, for handkin fit.
    if (const char* out = std::getenv("HANDKIN_BENCH_POSES")) {
      std::error_code ec;
      std::filesystem::create_directories(out, ec);
      const std::pair<const char*, const PoseSet*> sets[] = {
          {"segmented.json", &seg_set}, {"images.json", &image_set}, {"truth.json", &truth_set}};
      for (const auto& [name, set] : sets) {
        std::ofstream file(std::filesystem::path(out) / name);
        file << PoseSetJson(*set).dump();
        if (ec || !file.flush()) {
          std::fprintf(stderr, "HANDKIN_BENCH_POSES: cannot write %s in %s\n", name, out);
          return 1;
        }
      }
    }
    auto seg_fit = FitHand(seg_set, fo, pool, NoProgress());
    auto image_fit = FitHand(image_set, fo, pool, NoProgress());
    auto truth_fit = FitHand(truth_set, fo, pool, NoProgress());
    if (!seg_fit.ok() || !image_fit.ok() || !truth_fit.ok()) {
      std::fprintf(stderr, "fit failed\n");
      return 1;
    }
    PrintModelComparison(*seg_fit, *image_fit, *truth_fit);
  }
  if (phantom.empty()) std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace
}  // namespace handkin

int main(int argc, char** argv) {
  return handkin::Main(argc, argv);
}
