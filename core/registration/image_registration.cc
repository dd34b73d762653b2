#include "core/registration/image_registration.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>

#include "core/geometry/rotation.h"
#include "core/registration/icp.h"

namespace handkin {
namespace {

// The last motions: the registered ones, and the search's where a bone was discarded.
BoneMotions GuideOf(const std::vector<BonePoseEstimate>& poses, const BoneMotions& search) {
  BoneMotions guide = search;
  for (const BonePoseEstimate& e : poses) {
    if (e.status != PoseStatus::kDiscarded) guide[Index(e.bone)] = e.motion;
  }
  return guide;
}

// The registered motions of the bones registration passed as fine.
BoneMotions TrustedOf(const std::vector<BonePoseEstimate>& poses) {
  BoneMotions trusted;
  for (const BonePoseEstimate& e : poses) {
    if (e.status == PoseStatus::kOk) trusted[Index(e.bone)] = e.motion;
  }
  return trusted;
}

const BoneTemplate* TemplateOf(const ImageReference& reference, Bone bone) {
  for (const BoneTemplate& t : reference.templates) {
    if (t.bone == bone) return &t;
  }
  return nullptr;
}

const ReferenceBone* ReferenceOf(const ImageReference& reference, Bone bone) {
  for (const ReferenceBone& b : reference.bones) {
    if (b.points.bone == bone) return &b;
  }
  return nullptr;
}

const BonePoints* PointsOf(const std::vector<BonePoints>& points, Bone bone) {
  for (const BonePoints& b : points) {
    if (b.bone == bone) return &b;
  }
  return nullptr;
}

// The posture's NCC limit: min_ncc, or min_ncc_share of the median over its bones.
double NccLimit(const ImagePostureResult& r, const ImageRegistrationOptions& o) {
  std::vector<double> values;
  for (const BonePoseEstimate& e : r.poses) {
    if (e.status != PoseStatus::kDiscarded) values.push_back(r.ncc[Index(e.bone)]);
  }
  double limit = o.min_ncc;
  if (values.size() >= 3) {
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    limit = std::max(limit, o.min_ncc_share * values[values.size() / 2]);
  }
  return limit;
}

// One candidate pose for a bone the image doubts, and its template's NCC with the image.
struct ImageCandidate {
  RigidTransform start;   // the search's motion
  RigidTransform motion;  // the refinement's, or the start where the refinement lost the image
  std::optional<IcpResult> refinement;  // ICP from the start, if it ran
  bool refined = false;                 // motion is the refinement's
  double ncc = -1;
};

// The best of ICP started from each search's motion and, where ICP leaves the image behind,
// the search's motion itself. A search that found the bone where an earlier one did adds
// nothing (in the first pass both searches are one).
std::optional<ImageCandidate> BestFromSearches(const BonePoseEstimate& e,
                                               const std::vector<const BoneMotions*>& searches,
                                               const ReferenceBone& ref, const IcpTarget& target,
                                               const BoneTemplate& t, const GreyVolume& image,
                                               const ImageRegistrationOptions& o) {
  std::optional<ImageCandidate> best;
  std::vector<RigidTransform> tried;
  for (const BoneMotions* s : searches) {
    const auto& start = (*s)[Index(e.bone)];
    if (!start) continue;
    if (std::any_of(tried.begin(), tried.end(), [&](const RigidTransform& m) {
          return m.rotation.isApprox(start->rotation) && m.translation.isApprox(start->translation);
        }))
      continue;
    tried.push_back(*start);
    ImageCandidate c{*start, *start, std::nullopt, false,
                     TemplateNcc(t.fine, *start, image, o.search.template_samples)};
    const IcpResult icp = target.Refine(ref.points.points, *start, o.registration.icp);
    if (icp.pairs >= 3) {
      c.refinement = icp;
      // The points' refinement is finer than the image's where it keeps the image's answer.
      const double refined_ncc = TemplateNcc(t.fine, icp.motion, image, o.search.template_samples);
      if (refined_ncc >= c.ncc - o.image_choice_margin) {
        c.motion = icp.motion;
        c.refined = true;
        c.ncc = refined_ncc;
      }
    }
    if (!best || c.ncc > best->ncc) best = c;
  }
  return best;
}

// Each pose's template NCC with the image.
void MeasureNcc(const ImageReference& reference, const GreyVolume& image,
                const ImageRegistrationOptions& o, ImagePostureResult& r) {
  for (const BonePoseEstimate& e : r.poses) {
    if (e.status == PoseStatus::kDiscarded) continue;
    if (const BoneTemplate* t = TemplateOf(reference, e.bone))
      r.ncc[Index(e.bone)] = TemplateNcc(t->fine, e.motion, image, o.search.template_samples);
  }
}

// Poses below the posture's NCC limit flagged.
void FlagImageMismatches(double limit, ImagePostureResult& r) {
  for (BonePoseEstimate& e : r.poses) {
    if (e.status == PoseStatus::kDiscarded || r.ncc[Index(e.bone)] >= limit) continue;
    AddFlag(e, "image-mismatch");
    if (e.status == PoseStatus::kOk) e.status = PoseStatus::kFlagged;
    e.review_priority = e.review_priority == 0 ? 1 : std::min(e.review_priority, 1);
  }
}

std::vector<Bone> BonesOf(const ImageReference& reference) {
  std::vector<Bone> bones;
  for (const ReferenceBone& b : reference.bones) bones.push_back(b.points.bone);
  return bones;
}

}  // namespace

bool ImageRegistrationOptions::IsValid(std::string* why) const {
  if (!search.IsValid(why) || !points.IsValid(why) || !registration.IsValid(why)) return false;
  if (passes < 1 || passes > 5) {
    *why = fmt::format("passes {} must lie in [1, 5]", passes);
    return false;
  }
  if (!(min_ncc_share >= 0 && min_ncc_share <= 1) || !(min_ncc >= -1 && min_ncc <= 1) ||
      research_candidate_factor < 1 || research_candidate_factor * search.refine_candidates > 40 ||
      !(image_choice_margin >= 0 && image_choice_margin <= 1)) {
    *why =
        "min_ncc_share and image_choice_margin must lie in [0, 1] and research_candidate_factor in "
        "[1, 40 / refine_candidates]";
    return false;
  }
  return true;
}

ImageRegistrationOptions ImageRegistrationOptions::From(const RegistrationOptions& registration) {
  ImageRegistrationOptions o;
  o.registration = registration;
  o.search.seed = registration.seed;
  return o;
}

double ChooseByImage(const ImageReference& reference, const GreyVolume& image,
                     const std::vector<BonePoints>& points,
                     const std::vector<const BoneMotions*>& searches,
                     const ImageRegistrationOptions& o, ImagePostureResult& r) {
  MeasureNcc(reference, image, o, r);
  const double limit = NccLimit(r, o);
  for (BonePoseEstimate& e : r.poses) {
    if (e.status == PoseStatus::kDiscarded) continue;
    const double now = r.ncc[Index(e.bone)];
    if (now >= limit && !HasFlag(e, "fallback")) continue;
    const BoneTemplate* t = TemplateOf(reference, e.bone);
    const ReferenceBone* ref = ReferenceOf(reference, e.bone);
    const BonePoints* y = PointsOf(points, e.bone);
    if (!t || !ref || !y || y->points.size() < 3) continue;
    const IcpTarget target(y->points, o.registration.icp.normal_neighbours);
    const auto best = BestFromSearches(e, searches, *ref, target, *t, image, o);
    if (!best || best->ncc <= now + o.image_choice_margin) continue;
    e.motion = best->motion;
    e.clustered_motion = best->start;  // what the refinement started from
    e.refined = best->refined;
    e.refinement = best->refinement;
    e.chosen_cluster = -1;  // the clusters stay, for a review
    // The repeats' spread described the pose the points chose, not this one.
    e.sigma_r = DegToRad(5.0);
    e.sigma_t = 1.0;
    // Every flag and note so far is registration's, on the pose the points chose ("from-image"
    // comes after the last pass).
    e.flags = {"chosen-by-image"};
    e.notes = {"points-pose-replaced"};
    e.path = "image-search";
    e.status = PoseStatus::kFlagged;
    e.review_priority = 1;
    r.ncc[Index(e.bone)] = best->ncc;
  }
  return limit;
}

StatusOr<ImageReference> PrepareImageReference(LabelVolume labels, const GreyVolume& image,
                                               const ImageRegistrationOptions& o,
                                               ParallelFor& parallel) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgumentError("image-registration-options-invalid", why);
  ImageReference r;
  HANDKIN_ASSIGN_OR_RETURN(r.templates, MakeBoneTemplates(labels, image, o.search, parallel));
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> points,
                           ExtractBonePoints(labels, &image, {}, o.points, parallel));
  for (BonePoints& b : points)
    r.bones.push_back(PrepareReferenceBone(std::move(b), o.registration));
  r.labels = std::move(labels);
  return r;
}

StatusOr<std::vector<ImagePostureResult>> RegisterIntoImages(
    const ImageReference& reference, const std::vector<ImagePosture>& postures,
    const ImageRegistrationOptions& o, ParallelFor& parallel, Progress& progress) {
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgumentError("image-registration-options-invalid", why);
  for (const ImagePosture& p : postures) {
    if (!p.image || p.image->values.empty())
      return InvalidArgumentError("image-missing", fmt::format("posture {} has no image", p.name));
  }
  const std::vector<Bone> bones = BonesOf(reference);
  const int64_t total = static_cast<int64_t>(postures.size()) * (1 + o.passes);
  std::atomic<int64_t> done{0};
  std::vector<ImagePostureResult> out(postures.size());
  parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t p) {
    if (progress.IsCancelled()) {
      out[p].search.cancelled = true;  // not looked for at all
      return;
    }
    out[p].search =
        SearchBonesInImage(reference.templates, *postures[p].image, o.search, nullptr, &progress);
    if (out[p].search.cancelled) return;
    out[p].searched = out[p].search.motions;
    progress.Update(++done, total, fmt::format("{} found in its image", postures[p].name));
  });
  // A search stopped part-way leaves bones without motions: never propagated or registered,
  // whatever IsCancelled answers later.
  const auto stopped = [&] {
    return progress.IsCancelled() ||
           std::any_of(out.begin(), out.end(),
                       [](const ImagePostureResult& r) { return r.search.cancelled; });
  };
  for (int pass = 0; pass < o.passes; ++pass) {
    if (stopped()) return CancelledError("registration stopped");
    // Each posture's points from its image, guided by the last motions ...
    std::vector<PosturePoints> points(postures.size());
    std::vector<Status> failed(postures.size());
    parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t p) {
      const GreyVolume& image = *postures[p].image;
      if (pass > 0) {
        // The bones registration did not pass looked for again from their parents' poses,
        // harder.
        const BoneMotions trusted = TrustedOf(out[p].poses);
        ImageSearchOptions harder = o.search;
        harder.refine_candidates *= o.research_candidate_factor;
        out[p].search = SearchBonesInImage(reference.templates, image, harder, &trusted, &progress);
        if (out[p].search.cancelled) return;
      }
      const BoneMotions& guide = out[p].search.motions;
      const LabelVolume guide_labels =
          PropagateLabels(reference.labels, guide, image.grid, Serial());
      auto extracted = ExtractBonePoints(guide_labels, &image, bones, o.points, Serial());
      if (!extracted.ok()) {
        failed[p] = extracted.status();
        return;
      }
      points[p].name = postures[p].name;
      points[p].points = std::move(*extracted);
    });
    for (const Status& s : failed) HANDKIN_RETURN_IF_ERROR(s);
    if (stopped()) return CancelledError("registration stopped");
    // ... registered as segmented postures are.
    auto poses = RegisterPostures(reference.bones, points, o.registration, parallel);
    for (size_t p = 0; p < postures.size(); ++p) out[p].poses = std::move(poses[p]);
    parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t p) {
      const GreyVolume& image = *postures[p].image;
      const double limit = ChooseByImage(reference, image, points[p].points,
                                         {&out[p].searched, &out[p].search.motions}, o, out[p]);
      FlagImageMismatches(limit, out[p]);
      progress.Update(++done, total, fmt::format("{} pass {}", postures[p].name, pass + 1));
    });
  }
  parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t p) {
    const BoneMotions last = GuideOf(out[p].poses, out[p].search.motions);
    out[p].propagated = PropagateLabels(reference.labels, last, postures[p].image->grid, Serial());
    for (BonePoseEstimate& e : out[p].poses) e.notes.push_back("from-image");
  });
  return out;
}

}  // namespace handkin
