// Registration of one bone from point sets: the motion is recovered from different samplings
// of the same surface despite noise, outliers and a missing part; a symmetric shape is
// flagged; the confidences follow eqs. 5-6.
#include "core/registration/registration.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/geometry/rotation.h"
#include "core/phantom/bone_meshes.h"
#include "core/util/random.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

// n points sampled uniformly (by area) on a mesh, with inward normals.
BonePoints SampleSurface(const TriangleMesh& mesh, Bone bone, int n, uint64_t seed) {
  std::vector<double> cumulative;
  double total = 0;
  for (const auto& t : mesh.triangles) {
    total += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                       .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                       .norm();
    cumulative.push_back(total);
  }
  Rng rng(seed);
  BonePoints p;
  p.bone = bone;
  for (int i = 0; i < n; ++i) {
    const size_t t = std::lower_bound(cumulative.begin(), cumulative.end(), rng.Uniform() * total) -
                     cumulative.begin();
    const auto& tri = mesh.triangles[std::min(t, mesh.triangles.size() - 1)];
    double u = rng.Uniform(), v = rng.Uniform();
    if (u + v > 1) u = 1 - u, v = 1 - v;
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d e1 = mesh.vertices[tri[1]] - a, e2 = mesh.vertices[tri[2]] - a;
    p.points.push_back(a + u * e1 + v * e2);
    p.normals.push_back(-e1.cross(e2).normalized());
  }
  for (const auto& x : p.points) p.centroid += x / n;
  return p;
}

BonePoints Moved(const BonePoints& in, const RigidTransform& m) {
  BonePoints out = in;
  for (auto& x : out.points) x = m * x;
  for (auto& n : out.normals) n = m.rotation * n;
  out.centroid = m * in.centroid;
  return out;
}

TEST(RegisterBone, RecoversAMotionFromAnotherSamplingWithNoiseOutliersAndAGap) {
  const TriangleMesh mesh = *LoadBoneMesh(Bone::kMC3);
  const BonePoints x = SampleSurface(mesh, Bone::kMC3, 8000, 1);
  BonePoints y0 = SampleSurface(mesh, Bone::kMC3, 8000, 2);
  Rng rng(3);
  // A missing part (a segmenter's gap), noise and outliers.
  const Eigen::Vector3d hole = y0.points[17];
  BonePoints y;
  y.bone = Bone::kMC3;
  for (size_t i = 0; i < y0.points.size(); ++i) {
    if ((y0.points[i] - hole).norm() < 6.0) continue;
    y.points.push_back(y0.points[i] + Eigen::Vector3d(rng.Normal(0, 0.05), rng.Normal(0, 0.05),
                                                      rng.Normal(0, 0.05)));
    y.normals.push_back(y0.normals[i]);
  }
  for (int i = 0; i < 500; ++i) {
    y.points.push_back(y0.centroid + Eigen::Vector3d(rng.Uniform(-20, 20), rng.Uniform(-20, 20),
                                                     rng.Uniform(-20, 20)));
    y.normals.push_back(RandomUnitVector(rng));
  }
  for (const auto& p : y.points) y.centroid += p / static_cast<double>(y.points.size());
  const RigidTransform truth = RigidTransform::FromCentroidDisplacement(
      Rot(Eigen::Vector3d(1, 2, 0.5).normalized(), DegToRad(70)), Eigen::Vector3d(12, -30, 5),
      x.centroid);
  const BonePoints moved = Moved(y, truth);

  RegistrationOptions o;
  o.repeats = 30;
  ThreadPool pool(2);
  const ReferenceBone ref = PrepareReferenceBone(x, o);
  const BonePoseEstimate e = RegisterBone(ref, moved, "p01", o, pool);
  EXPECT_EQ(e.status, PoseStatus::kOk) << (e.flags.empty() ? "" : e.flags[0]);
  EXPECT_LT(RadToDeg(AngDist(e.motion.rotation, truth.rotation)), 0.3);
  EXPECT_LT(
      (e.motion.CentroidDisplacement(e.centroid) - truth.CentroidDisplacement(e.centroid)).norm(),
      0.1);
  EXPECT_TRUE(e.refined);
  // The clusters alone are close, the refinement closer.
  EXPECT_LT(RadToDeg(AngDist(e.clustered_motion.rotation, truth.rotation)), 5.0);
  // Eq. 5: sigma_r is the spread over sqrt(n - 1); the repeats mostly agree.
  const PoseCluster& c = e.clusters[e.chosen_cluster];
  EXPECT_GT(2 * c.size, e.repeats);  // a majority
  EXPECT_NEAR(c.sigma_r, c.spread_r / std::sqrt(c.size - 1.0), 1e-12);
  EXPECT_EQ(e.repeats, 30);
}

TEST(RegisterBone, IsDeterministicForASeed) {
  const TriangleMesh mesh = *LoadBoneMesh(Bone::kPP2);
  const BonePoints x = SampleSurface(mesh, Bone::kPP2, 3000, 4);
  const RigidTransform truth{Rot(Eigen::Vector3d::UnitZ(), 0.6), Eigen::Vector3d(3, 4, 5)};
  const BonePoints y = Moved(SampleSurface(mesh, Bone::kPP2, 3000, 5), truth);
  RegistrationOptions o;
  o.repeats = 12;
  ThreadPool pool(2);
  const ReferenceBone ref = PrepareReferenceBone(x, o);
  const auto a = RegisterBone(ref, y, "p02", o, pool);
  const auto b = RegisterBone(ref, y, "p02", o, Serial());
  EXPECT_EQ(a.motion.rotation, b.motion.rotation);  // bit for bit, whatever the threads
  o.seed = 2;
  const auto c = RegisterBone(ref, y, "p02", o, pool);
  EXPECT_NE(a.clustered_motion.rotation, c.clustered_motion.rotation);
}

TEST(RegisterBone, FlagsTheAmbiguityOfASymmetricShape) {
  // An ellipsoid looks the same after half turns about each of its axes: the repeats cannot
  // agree on one pose, and the registration must say so instead of guessing silently.
  TriangleMesh ellipsoid;
  const int m = 40;
  for (int i = 0; i <= m; ++i) {
    for (int j = 0; j < 2 * m; ++j) {
      const double th = M_PI * i / m, ph = M_PI * j / m;
      ellipsoid.vertices.emplace_back(14 * std::sin(th) * std::cos(ph),
                                      6 * std::sin(th) * std::sin(ph), 4 * std::cos(th));
    }
  }
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < 2 * m; ++j) {
      const int a = i * 2 * m + j, b = i * 2 * m + (j + 1) % (2 * m), c = a + 2 * m, d = b + 2 * m;
      ellipsoid.triangles.push_back({a, c, b});
      ellipsoid.triangles.push_back({b, c, d});
    }
  }
  const BonePoints x = SampleSurface(ellipsoid, Bone::kPM3, 5000, 6);
  const RigidTransform truth{Rot(Eigen::Vector3d(0.3, 1, 0.2).normalized(), 0.8),
                             Eigen::Vector3d(5, 0, -2)};
  const BonePoints y = Moved(SampleSurface(ellipsoid, Bone::kPM3, 5000, 7), truth);
  RegistrationOptions o;
  o.repeats = 60;
  ThreadPool pool(2);
  const BonePoseEstimate e = RegisterBone(PrepareReferenceBone(x, o), y, "p03", o, pool);
  EXPECT_NE(e.status, PoseStatus::kOk);
  const bool ambiguous = std::find(e.flags.begin(), e.flags.end(), "ambiguous") != e.flags.end();
  EXPECT_TRUE(ambiguous || e.status == PoseStatus::kDiscarded);
  ASSERT_GE(e.clusters.size(), 2u);  // every cluster is kept for review
}

TEST(Icp, RefinesAFewDegreesOffToTheTruth) {
  const TriangleMesh mesh = *LoadBoneMesh(Bone::kPP3);
  const BonePoints x = SampleSurface(mesh, Bone::kPP3, 6000, 8);
  const RigidTransform truth{Rot(Eigen::Vector3d(1, 1, 0).normalized(), 0.9),
                             Eigen::Vector3d(-5, 7, 2)};
  const BonePoints y = Moved(SampleSurface(mesh, Bone::kPP3, 6000, 9), truth);
  const IcpTarget target(y.points, 12);
  // 5 degrees about the bone's own centroid and 0.8 mm off.
  const RigidTransform start = RigidTransform::FromCentroidDisplacement(
      Rot(Eigen::Vector3d(0, 0.6, 0.8), DegToRad(5)) * truth.rotation,
      truth.CentroidDisplacement(x.centroid) + Eigen::Vector3d(0.8, 0, 0), x.centroid);
  const IcpResult r = target.Refine(x.points, start, IcpOptions{});
  EXPECT_LT(RadToDeg(AngDist(r.motion.rotation, truth.rotation)), 0.1);
  EXPECT_LT(r.rms_mm, r.initial_rms_mm);
  EXPECT_LT(r.rms_mm, 0.05);
}

// A dark banding stripe along a small bone moves the image's edge inward over a whole side:
// a coherent patch, too large to trim. The robust weights keep the fit on the rest.
TEST(Icp, HoldsAgainstAPatchOfPointsDisplacedTogether) {
  const TriangleMesh mesh = *LoadBoneMesh(Bone::kPD5);
  const BonePoints x = SampleSurface(mesh, Bone::kPD5, 3000, 21);
  const RigidTransform truth{Rot(Eigen::Vector3d(0, 1, 1).normalized(), 0.6),
                             Eigen::Vector3d(3, -2, 4)};
  BonePoints y0 = SampleSurface(mesh, Bone::kPD5, 3000, 22);
  // A quarter of the surface, on one side of the long axis, 0.6 mm inward.
  Eigen::Vector3d c = y0.centroid;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : y0.points) cov += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
  const Eigen::Vector3d side = pca.eigenvectors().col(1);  // across the bone
  std::vector<double> across;
  for (const auto& p : y0.points) across.push_back((p - c).dot(side));
  std::vector<double> sorted = across;
  std::sort(sorted.begin(), sorted.end());
  const double cut = sorted[sorted.size() * 3 / 4];
  int displaced = 0;
  for (size_t k = 0; k < y0.points.size(); ++k) {
    if (across[k] < cut) continue;
    y0.points[k] += 0.6 * y0.normals[k];  // normals point into the bone
    ++displaced;
  }
  ASSERT_GT(displaced, 600);
  const BonePoints y = Moved(y0, truth);
  const IcpTarget target(y.points, 12);
  IcpOptions plain;
  plain.robust_width = 0;
  const double plain_deg =
      RadToDeg(AngDist(target.Refine(x.points, truth, plain).motion.rotation, truth.rotation));
  const double robust_deg = RadToDeg(
      AngDist(target.Refine(x.points, truth, IcpOptions{}).motion.rotation, truth.rotation));
  std::printf("started at the truth: plain ICP %.2f deg off, robust %.2f deg\n", plain_deg,
              robust_deg);
  EXPECT_GT(plain_deg, 0.3) << "the patch must pull a plain fit, or this tests nothing";
  EXPECT_LT(robust_deg, 0.25);
  EXPECT_LT(robust_deg, 0.5 * plain_deg);
}

TEST(Icp, RefusesARobustWidthThatWouldWeighAwayTheInliers) {
  std::string why;
  IcpOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.robust_width = 0;  // plain least squares
  EXPECT_TRUE(o.IsValid(&why)) << why;
  for (double bad : {0.5, -1.0, std::nan(""), HUGE_VAL}) {
    o.robust_width = bad;
    why.clear();
    EXPECT_FALSE(o.IsValid(&why)) << bad;
    EXPECT_NE(why.find("robust width"), std::string::npos) << why;
  }
}

// Where clustering found no mode, the bone still gets a pose: ICP from its parent's motion
// (a phalanx moves with the bone it hinges on) or from its principal axes, flagged as such.
TEST(FallBack, ABoneClusteringFailedOnIsFoundFromItsParentsMotion) {
  RegistrationOptions o;
  const TriangleMesh pp = *LoadBoneMesh(Bone::kPP3), pm = *LoadBoneMesh(Bone::kPM3);
  const RigidTransform truth{Rot(Eigen::Vector3d(1, 0.2, 0).normalized(), 0.5),
                             Eigen::Vector3d(3, -2, 1)};
  // The middle phalanx flexes 8 degrees further than its parent about a hinge near its base.
  const BonePoints pm_ref = SampleSurface(pm, Bone::kPM3, 4000, 3);
  const RigidTransform flex{Rot(Eigen::Vector3d(1, 0, 0), DegToRad(8)), Eigen::Vector3d::Zero()};
  const RigidTransform pm_truth =
      truth * RigidTransform::FromCentroidDisplacement(flex.rotation, Eigen::Vector3d::Zero(),
                                                       pm_ref.centroid);
  std::vector<ReferenceBone> reference = {
      PrepareReferenceBone(SampleSurface(pp, Bone::kPP3, 4000, 1), o),
      PrepareReferenceBone(pm_ref, o)};
  const std::vector<BonePoints> posture = {Moved(SampleSurface(pp, Bone::kPP3, 4000, 2), truth),
                                           Moved(SampleSurface(pm, Bone::kPM3, 4000, 4), pm_truth)};
  std::vector<BonePoseEstimate> estimates(2);
  estimates[0].bone = Bone::kPP3;
  estimates[0].motion = truth;
  estimates[0].repeats = 100;
  estimates[1].bone = Bone::kPM3;
  estimates[1].centroid = pm_ref.centroid;
  estimates[1].status = PoseStatus::kDiscarded;
  estimates[1].flags = {"no-estimate"};
  FallBackWhereClusteringFailed(reference, posture, estimates, o);
  const BonePoseEstimate& e = estimates[1];
  EXPECT_EQ(e.status, PoseStatus::kFlagged);
  EXPECT_NE(std::find(e.flags.begin(), e.flags.end(), "fallback"), e.flags.end());
  EXPECT_EQ(std::find(e.flags.begin(), e.flags.end(), "no-estimate"), e.flags.end());
  EXPECT_LT(RadToDeg(AngDist(e.motion.rotation, pm_truth.rotation)), 0.5);
  EXPECT_LT((e.motion.CentroidDisplacement(pm_ref.centroid) -
             pm_truth.CentroidDisplacement(pm_ref.centroid))
                .norm(),
            0.1);
  EXPECT_GT(e.sigma_r, 0.0);
}

// Clustering that found only a cluster too small to be a pose leaves the bone without one
// unless it falls back too: from that cluster, its parent, its principal axes.
TEST(FallBack, ABoneWhoseOnlyClusterWasTooSmallGetsAPose) {
  RegistrationOptions o;
  const TriangleMesh pd = *LoadBoneMesh(Bone::kPD3);
  const RigidTransform truth{Rot(Eigen::Vector3d(0.3, 1, 0).normalized(), 0.7),
                             Eigen::Vector3d(2, 4, -1)};
  const BonePoints ref = SampleSurface(pd, Bone::kPD3, 2000, 5);
  std::vector<ReferenceBone> reference = {PrepareReferenceBone(ref, o)};
  const std::vector<BonePoints> posture = {Moved(SampleSurface(pd, Bone::kPD3, 2000, 6), truth)};
  std::vector<BonePoseEstimate> estimates(1);
  BonePoseEstimate& e = estimates[0];
  e.bone = Bone::kPD3;
  e.centroid = ref.centroid;
  e.repeats = 4;
  PoseCluster small;  // four repeats, 3 degrees off
  small.size = 4;
  small.rotation = Rot(Eigen::Vector3d(1, 0, 0), DegToRad(3)) * truth.rotation;
  small.displacement = truth.CentroidDisplacement(ref.centroid);
  e.clusters = {small};
  e.chosen_cluster = 0;
  e.clustered_motion =
      RigidTransform::FromCentroidDisplacement(small.rotation, small.displacement, ref.centroid);
  e.motion = e.clustered_motion;
  e.status = PoseStatus::kDiscarded;
  e.flags = {"cluster-too-small", "ambiguous"};
  FallBackWhereClusteringFailed(reference, posture, estimates, o);
  EXPECT_EQ(e.chosen_cluster, -1) << "the pose is ICP's, not the small cluster's";
  EXPECT_EQ(std::find(e.flags.begin(), e.flags.end(), "ambiguous"), e.flags.end());
  EXPECT_EQ(e.status, PoseStatus::kFlagged);
  EXPECT_NE(std::find(e.flags.begin(), e.flags.end(), "fallback"), e.flags.end());
  EXPECT_EQ(std::find(e.flags.begin(), e.flags.end(), "cluster-too-small"), e.flags.end());
  EXPECT_LT(RadToDeg(AngDist(e.motion.rotation, truth.rotation)), 0.5);
  ClassifyFlags(estimates);
  EXPECT_EQ(e.path.rfind("fallback-from-", 0), 0u) << e.path;
  EXPECT_EQ(e.review_priority, 1);
}

TEST(FallBack, ABoneWithoutPointsIsAnsweredAsDiscarded) {
  RegistrationOptions o;
  o.repeats = 10;
  const TriangleMesh pd = *LoadBoneMesh(Bone::kPD5);
  std::vector<ReferenceBone> reference = {
      PrepareReferenceBone(SampleSurface(pd, Bone::kPD5, 2000, 1), o)};
  PosturePoints posture{"p01", {BonePoints{}}};
  posture.points[0].bone = Bone::kPD5;  // segmented, but no point came out of it
  ThreadPool pool(2);
  const auto out = RegisterPostures(reference, {posture}, o, pool);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].size(), 1u) << "the bone is missing from the answer";
  EXPECT_EQ(out[0][0].status, PoseStatus::kDiscarded);
  EXPECT_EQ(out[0][0].flags, std::vector<std::string>{"no-points"});
}

// Flags say "look at this"; how a pose was found is a note. Measured precision decides which
// is which (registration.cc's table); the most urgent come first.
TEST(ClassifyFlags, KeepsReasonsToReviewAndMovesTheRestToNotes) {
  std::vector<BonePoseEstimate> e(4);
  e[0].flags = {"ambiguous", "anatomy-agrees", "refinement-moved-far"};  // settled by anatomy
  e[1].flags = {"ambiguous"};                                            // nothing settled it
  e[2].flags = {"fallback", "fallback-from-parent", "poor-fit"};
  e[3].flags = {"chosen-by-anatomy", "symmetric-twin"};
  for (auto& x : e) x.status = PoseStatus::kFlagged;
  ClassifyFlags(e);
  EXPECT_TRUE(e[0].flags.empty());
  EXPECT_EQ(e[0].status, PoseStatus::kOk);
  EXPECT_EQ(e[0].review_priority, 0);
  EXPECT_EQ(e[0].notes.size(), 3u);
  EXPECT_EQ(e[0].path, "clusters");
  EXPECT_EQ(e[1].flags, std::vector<std::string>{"ambiguous"});
  EXPECT_EQ(e[1].status, PoseStatus::kFlagged);
  EXPECT_EQ(e[1].review_priority, 2);
  EXPECT_EQ(e[2].flags, (std::vector<std::string>{"fallback", "poor-fit"}));
  EXPECT_EQ(e[2].review_priority, 1);
  EXPECT_EQ(e[2].path, "fallback-from-parent");
  EXPECT_EQ(e[3].status, PoseStatus::kOk);
  EXPECT_EQ(e[3].path, "clusters-chosen-by-anatomy");
}

}  // namespace
}  // namespace handkin
