// Registration of bones: every bone's rigid motion from the reference posture to a posture
// (paper Section II-B), with its confidence and, where the data cannot decide, a flag.
//
// For each bone the parameter-clustering estimate (pose_clustering.h) is repeated
// `repeats` times on different random subsets. The repeats' rotations are clustered
// (greedy: the estimate with most neighbours within `cluster_threshold_deg` and those
// neighbours form a cluster; repeat). The largest cluster is chosen; where another comes
// close to it in size (`ambiguity_ratio`) and does not refine to the same pose, the bone is
// near-symmetric and the choice is made
// the way the paper's authors made it by eye (Fig. 5): the cluster implying the smaller
// rotation about the bone's long axis relative to its neighbouring bone wins, and the pose
// is flagged for review. From the chosen cluster C come the mean rotation (eq. 3), the mean
// displacement of the centroid (eq. 4) and the confidences sigma_r, sigma_t (eqs. 5, 6); a
// cluster of fewer than `min_cluster_size` discards the pose. A trimmed point-to-plane ICP
// (icp.h) then refines the motion on all points; it is taken if it fits better, and a
// refinement that had to travel far (the clusters were off) flags the pose for review.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/registration/bone_points.h"
#include "core/registration/icp.h"
#include "core/registration/pose_clustering.h"
#include "core/registration/triple_point_set.h"
#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"

namespace handkin {

struct RegistrationOptions {
  int repeats = 100;
  uint64_t seed = 1;
  int subsample = 600;  // points per bone that triples are drawn from
  ClusteringOptions clustering;
  double cluster_threshold_deg = 10.0;
  int min_cluster_size = 10;
  double ambiguity_ratio = 0.5;
  bool refine = true;
  IcpOptions icp;
  // A refinement that moves farther than this from the clusters' estimate flags the pose.
  double max_refinement_deg = 10.0;
  double max_refinement_mm = 2.0;
  // A bone whose refined fit leaves residuals above this multiple of the posture's median
  // (over its bones) is flagged "poor-fit": the points do not lie on one another.
  double poor_fit_factor = 2.0;
  bool IsValid(std::string* why) const;
};

enum class PoseStatus { kOk, kFlagged, kDiscarded, kReviewed };
std::string_view NameOf(PoseStatus status);
std::optional<PoseStatus> PoseStatusFromName(std::string_view name);

struct PoseCluster {
  int size = 0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // eq. 3 over the cluster
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();  // eq. 4: of the centroid (mm)
  double sigma_r = 0;                                      // eq. 5 (radians)
  double sigma_t = 0;                                      // eq. 6 (mm)
  double spread_r = 0;  // RMS angular distance of the members from the mean (radians)
};

struct BonePoseEstimate {
  Bone bone = Bone::kMC2;
  std::string posture;
  RigidTransform motion;                               // the result, reference -> posture
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the reference points (mm)
  double sigma_r = 0;                                  // of the chosen cluster (radians), eq. 5
  double sigma_t = 0;                                  // mm, eq. 6
  int repeats = 0;                                     // repeats that produced an estimate
  std::vector<PoseCluster> clusters;                   // largest first
  int chosen_cluster = -1;
  PoseStatus status = PoseStatus::kOk;
  // Reasons to review the pose (after ClassifyFlags: only flags that predict an error), and
  // notes on how it was found that do not.
  std::vector<std::string> flags;
  std::vector<std::string> notes;
  int review_priority = 0;  // 1: look first (fallback, implausible); 2: then (poor-fit); 0: none
  // Which path produced the pose: "clusters", "clusters-chosen-by-anatomy",
  // "fallback-from-parent", "fallback-from-principal-axes", "fallback-from-small-cluster",
  // "image-search" (image_registration.h: ChooseByImage), or
  // "none" (discarded).
  std::string path = "clusters";
  RigidTransform clustered_motion;      // before refinement
  std::optional<IcpResult> refinement;  // set if refinement ran
  bool refined = false;                 // the refinement was taken
};

// A reference-posture bone, prepared once for all postures.
struct ReferenceBone {
  BonePoints points;
  TriplePointSet triples;
  Eigen::Vector3d long_axis = Eigen::Vector3d::UnitZ();          // principal axis of the points
  Eigen::Matrix3d principal_axes = Eigen::Matrix3d::Identity();  // columns, largest first
};
ReferenceBone PrepareReferenceBone(BonePoints points, const RegistrationOptions& options);

// One bone; repeats run on `parallel`. Deterministic for options.seed, bone and posture.
BonePoseEstimate RegisterBone(const ReferenceBone& reference, const BonePoints& posture_points,
                              const std::string& posture, const RegistrationOptions& options,
                              ParallelFor& parallel);

// Checks every bone's chosen cluster against its neighbour's pose, in tree order (parents
// first): where comparable clusters compete (a near-symmetric bone) the one implying the
// least twist about the bone's long axis wins, and a cluster that is anatomically impossible
// (the bone end over end, or the joint's ends pulled apart, or half a turn about the long
// axis) gives way to the largest plausible one. Changes are flagged "chosen-by-anatomy"; with
// no plausible cluster the pose is flagged "implausible". Fallbacks and discarded poses are
// left as they are.
void ResolveByAnatomy(const std::vector<ReferenceBone>& reference,
                      const std::vector<BonePoints>& posture_points,
                      std::vector<BonePoseEstimate>& estimates, const RegistrationOptions& options);

// Where clustering found no mode for a bone ("no-estimate": a small bone, a coarse grid), or
// only one too small to be a pose ("cluster-too-small"), ICP is started from that small
// cluster, from its parent bone's motion and from the four alignments of the principal axes,
// and the best fit taken: flagged "fallback" and "fallback-from-parent", "-principal-axes" or
// "-small-cluster", its σ taken over the starts that reached the same pose ("fallback-one-
// start" when only one did). Parents first. A bone without points stays discarded.
void FallBackWhereClusteringFailed(const std::vector<ReferenceBone>& reference,
                                   const std::vector<BonePoints>& posture_points,
                                   std::vector<BonePoseEstimate>& estimates,
                                   const RegistrationOptions& options);

// Whether the pose carries `flag`, and adding a flag once (the status is the caller's).
bool HasFlag(const BonePoseEstimate& e, std::string_view flag);
void AddFlag(BonePoseEstimate& e, std::string flag);

// Flags "poor-fit" every refined bone whose ICP residual exceeds poor_fit_factor times the
// median over the posture's bones (needs three or more bones).
void FlagPoorFits(std::vector<BonePoseEstimate>& estimates, const RegistrationOptions& options);

// Splits every estimate's flags into reasons to review (flags, with a review_priority) and
// notes, by a table of what each flag has been measured to predict, and sets status and path.
void ClassifyFlags(std::vector<BonePoseEstimate>& estimates);

// A posture's bone points, for registering many postures at once.
struct PosturePoints {
  std::string name;
  std::vector<BonePoints> points;
};

// Every bone of every posture that both point sets have, all (posture, bone) pairs in
// parallel; then, per posture, FallBackWhereClusteringFailed, ResolveByAnatomy, FlagPoorFits
// and ClassifyFlags. A bone both have is always answered: one with too few points is discarded
// and flagged "no-points". Progress counts bone pairs.
std::vector<std::vector<BonePoseEstimate>> RegisterPostures(
    const std::vector<ReferenceBone>& reference, const std::vector<PosturePoints>& postures,
    const RegistrationOptions& options, ParallelFor& parallel, Progress& progress = NoProgress());

// One posture: RegisterPostures for it alone. Progress counts bones.
std::vector<BonePoseEstimate> RegisterPosture(const std::vector<ReferenceBone>& reference,
                                              const std::vector<BonePoints>& posture_points,
                                              const std::string& posture,
                                              const RegistrationOptions& options,
                                              ParallelFor& parallel,
                                              Progress& progress = NoProgress());

}  // namespace handkin
