// Where each reference bone lies in an unsegmented posture image: the first step of
// registering bones straight into grey values (issue 18), before the paper's parameter
// clustering takes over on the image's own edges (image_registration.h).
//
// Each bone's template is the reference image inside the bone's mask dilated by
// `neighbourhood_mm` (the marrow, the dark cortical rim and the tissue against it), without
// the voxels of other bones. A motion is scored by the normalised cross-correlation (NCC) of
// the template with the posture image at the template's positions carried by that motion.
// The marrow's texture makes that score sharp but its basin narrow (a millimetre), so every
// search runs first on a coarse pyramid level and is then sharpened on the full image. The
// root, searched over shifts, uses a level whose basin is as wide as the shift grid's step
// (`coarse_voxel_mm`, a template dilated by `coarse_neighbourhood_mm`); a bone searched from
// its parent uses a finer one (`joint_coarse_voxel_mm`, `joint_coarse_neighbourhood_mm`),
// since its grid is dense over the joint's range and a small bone must still have a shape
// there.
//
// The bones are found along the hand's tree (MC2 first, then every joint's distal bone from
// its proximal bone's motion), so that a phalanx is looked for only where its joint lets it
// be, never on the neighbouring finger:
//  - MC2, the root, is looked for over a grid of shifts and small turns about its centroid:
//    between scans the whole hand moves a few millimetres and degrees.
//  - Every other bone starts from its parent's motion and is turned about its joint's pivot
//    (reference posture: the gap between the two bones, moved into the proximal bone's head)
//    over the joint kind's plausible range: its long axis swung anywhere within a cone
//    (evenly spaced directions), and twisted about itself by a few steps.
//  - The best `refine_candidates` distinct candidates (scored on the coarse level) are each
//    refined over all six degrees of freedom by Ceres (Levenberg-Marquardt on the NCC's
//    residual form, tricubic interpolation) on the coarse level; the two best are refined on
//    the full image, and the best NCC there wins. A phalanx's refinement is held to its joint
//    (`joint_slack_mm`): its pivot may leave where the parent carries it only at a cost.
// The result is a start within about a millimetre and a degree or two, not a pose to report.
#pragma once

#include <string>
#include <vector>

#include "core/registration/label_propagation.h"
#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct ImageSearchOptions {
  double neighbourhood_mm = 1.5;  // the template: the bone's mask dilated by this
  // The coarse level of a bone looked for over shifts (the root): as wide as the shift grid's
  // step, so that one of its candidates lies in the basin.
  double coarse_neighbourhood_mm = 3.0;
  double coarse_voxel_mm = 1.5;
  // The coarse level of a bone looked for from its parent: its grid is dense over the joint's
  // range already, so the level needs to tell the bone's shape apart more than it needs a
  // wide basin. At 1.5 mm a distal phalanx is four voxels across and a flexed middle phalanx's
  // true pose scores below wrong ones (p90 of the distal phalanges 4.9 vs 1.9 deg at 0.75 mm
  // on the 20-posture phantom).
  // Coarse levels average whole blocks of the image's voxels: 0.75 mm is 2 x 0.38 mm, and on
  // grids of 0.5 mm or coarser it is the image itself. MakeBoneTemplates and
  // SearchBonesInImage must be given the same levels and neighbourhoods.
  double joint_coarse_neighbourhood_mm = 2.0;
  double joint_coarse_voxel_mm = 0.75;
  int template_samples = 2500;  // template voxels used when refining (evenly drawn)
  int search_samples = 600;     // ... and when scoring the grid's candidates
  double swing_step_deg = 6.0;  // spacing of the long axis's directions in a joint's cone
  double root_shift_mm = 8.0;   // MC2 is looked for within this shift of where it was ...
  double root_shift_step_mm = 2.0;
  double root_turn_deg = 8.0;  // ... and these turns about each axis
  int refine_candidates = 3;
  int max_iterations = 30;
  // A phalanx stays on its joint: while it is refined, its pivot moving more than
  // `joint_slack_mm` from where its parent's motion carries the pivot costs `joint_weight` NCC
  // per mm^2 beyond (0: free), and candidates are compared with that cost. The grid's
  // candidates all keep the pivot there. Without it a small distal phalanx's refinement slides
  // into its parent's head or off the finger where the NCC is as good; 2 mm leaves room for a
  // joint centre that is not where the pivot estimate puts it and for the joint's own play.
  double joint_slack_mm = 2.0;
  double joint_weight = 0.05;
  uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

// Grey values at positions (mm, reference scanner frame), in a random order: the first k are
// an even sample of all.
struct TemplateSamples {
  std::vector<Eigen::Vector3d> positions;
  std::vector<float> values;
};

// A reference bone's grey values around it, on both levels, and where it turns against its
// parent.
struct BoneTemplate {
  Bone bone = Bone::kMC2;
  TemplateSamples fine;     // the reference image
  TemplateSamples coarse;   // its coarse level, in the wider neighbourhood
  bool root_level = false;  // on the root's coarse level (coarse_voxel_mm), not the joints'
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();    // of the mask's voxels
  Eigen::Vector3d long_axis = Eigen::Vector3d::UnitZ();  // unit, from the pivot outward
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();       // joint centre against the parent
};

// The templates of every bone in the label map (kInvalidArgument "image-grid-mismatch" if
// the image is not on the label map's grid). Bones run in parallel.
StatusOr<std::vector<BoneTemplate>> MakeBoneTemplates(const LabelVolume& labels,
                                                      const GreyVolume& image,
                                                      const ImageSearchOptions& options,
                                                      ParallelFor& parallel);

struct ImageSearchResult {
  BoneMotions motions;                       // reference -> posture; nullopt: no template
  std::array<double, kBoneCount> ncc{};      // of the chosen motion, on the refinement's samples
  std::array<int, kBoneCount> candidates{};  // grid candidates scored
  bool cancelled = false;                    // stopped before every bone was looked for
};

// Every template's bone found in `image`, along the tree; a bone whose parent has no motion is
// looked for as the root is. Bones with a motion in `known` (if given) are not looked for:
// their known motion is taken, and their children start from it. Serial: callers run postures
// in parallel. A `progress` that is cancelled stops the search before the next bone (a bone
// takes a fraction of a second; a posture several seconds); the bones not reached then have
// no motion, and `cancelled` says so.
ImageSearchResult SearchBonesInImage(const std::vector<BoneTemplate>& templates,
                                     const GreyVolume& image, const ImageSearchOptions& options,
                                     const BoneMotions* known = nullptr,
                                     const Progress* progress = nullptr);

// The NCC of template samples carried by `motion` with `image` (tricubic), over the first
// `count` positions.
double TemplateNcc(const TemplateSamples& samples, const RigidTransform& motion,
                   const GreyVolume& image, int count);

}  // namespace handkin
