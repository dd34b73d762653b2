// Registration of reference bones straight into unsegmented posture images (issue 18): the
// lab segments the reference posture only.
//
// For every posture:
//  1. SearchBonesInImage (image_search.h) finds each bone along the hand's tree by the
//     reference image's grey values: a start within a millimetre or so.
//  2. The reference label map is carried by those motions onto the posture's grid
//     (PropagateLabels), and each bone's points are extracted from the posture image with that
//     propagated mask as the guide, exactly as from a lab's segmentation (bone_points.h): the
//     dipolarity points near the mask's boundary moved to the image's own edge, so where the
//     guide is a little off the points still lie on the bone.
//  3. RegisterPostures (registration.h) registers the reference points to those points:
//     parameter clustering, ICP, the anatomy checks, flags - the confidences (eqs. 5, 6),
//     clusters and review API of segmented postures.
//     Where the points' pose is a fallback, or its template's NCC with the posture image falls
//     below `min_ncc_share` of the median over the posture's bones or below `min_ncc`, the
//     image chooses between it and ICP started from the searches' motions (first search and
//     last): ChooseByImage; a pose replaced so is flagged "chosen-by-image" (priority 1), its
//     path "image-search". A pose still below that limit is then flagged "image-mismatch"
//     (priority 1): the image does not show that bone there, whatever the points agreed on (a
//     guide on the wrong edges, a bone outside the field of view).
//  4. Between passes, the bones registration did not pass as fine (flagged or discarded) are
//     looked for again, each from its parent's registered motion (a wrong search of one bone
//     would otherwise mislead every bone distal to it), the others keeping their registered
//     motions; steps 2 and 3 then run again. After `passes` passes, the last motions (a
//     discarded bone: its search's) give the propagated segmentation that is returned.
// Each estimate carries the note "from-image".
#pragma once

#include <string>
#include <vector>

#include "core/registration/bone_points.h"
#include "core/registration/image_search.h"
#include "core/registration/label_propagation.h"
#include "core/registration/registration.h"
#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct ImageRegistrationOptions {
  ImageSearchOptions search;
  PointExtractionOptions points;
  RegistrationOptions registration;
  int passes = 2;  // propagate, extract and register this often
  double min_ncc_share = 0.7;
  double min_ncc = 0.3;
  // Bones looked for again between passes refine this many times the grid's candidates.
  int research_candidate_factor = 2;
  // A pose the image doubts (a fallback, or below the NCC limit) gives way to a search's motion
  // refined by ICP when the image prefers that by more than this much NCC; a search's motion
  // is taken unrefined where ICP loses more than this of its NCC.
  double image_choice_margin = 0.05;
  bool IsValid(std::string* why) const;
  // The defaults around a segmented registration's options; the search draws with its seed.
  static ImageRegistrationOptions From(const RegistrationOptions& registration);
};

// The reference posture, prepared once: its label map, its image's templates and its points.
struct ImageReference {
  LabelVolume labels;
  std::vector<BoneTemplate> templates;
  std::vector<ReferenceBone> bones;
};
StatusOr<ImageReference> PrepareImageReference(LabelVolume labels, const GreyVolume& image,
                                               const ImageRegistrationOptions& options,
                                               ParallelFor& parallel);

struct ImagePosture {
  std::string name;
  const GreyVolume* image = nullptr;  // not owned
};

struct ImagePostureResult {
  std::vector<BonePoseEstimate> poses;   // every reference bone
  LabelVolume propagated;                // on the posture image's grid
  ImageSearchResult search;              // the last pass's guide (registered bones kept)
  BoneMotions searched;                  // what the first search alone found
  std::array<double, kBoneCount> ncc{};  // of each pose's template with the image
};

// Step 3's choice, for one posture whose poses registration has just produced from `points`:
// measures each pose's template NCC with `image` into r.ncc, and where a pose is a fallback or
// below the posture's NCC limit, tries ICP on the same points from each search's motion (the
// search's motion itself where ICP loses more than image_choice_margin of its NCC). A small
// bone's points fit many poses about as well (a fallback picks by residual among starts that
// all fit); its grey values do not. The pose is replaced only when the image prefers the other
// by more than image_choice_margin. A replaced pose is flagged "chosen-by-image" (priority 1:
// the points and the image disagree) and nothing else, since the earlier flags described the
// points' pose (the note "points-pose-replaced" says there was one); its path is
// "image-search", its σ a fallback's 5° and 1 mm, clustered_motion the search's motion and
// refinement the ICP from it (refined: whether it was taken). Returns the NCC limit, which the
// "image-mismatch" flags are then set by: replacing poses raises the median.
double ChooseByImage(const ImageReference& reference, const GreyVolume& image,
                     const std::vector<BonePoints>& points,
                     const std::vector<const BoneMotions*>& searches,
                     const ImageRegistrationOptions& options, ImagePostureResult& r);

// Every posture; postures run in parallel. Progress counts postures and passes; a cancelled
// progress stops it (kCancelled) before the next bone of a search, before the next posture
// and between passes.
StatusOr<std::vector<ImagePostureResult>> RegisterIntoImages(
    const ImageReference& reference, const std::vector<ImagePosture>& postures,
    const ImageRegistrationOptions& options, ParallelFor& parallel,
    Progress& progress = NoProgress());

}  // namespace handkin
