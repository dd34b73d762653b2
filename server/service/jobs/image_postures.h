// The registration job's second path (issue 18): postures uploaded with an image and no label
// map are registered straight into their grey values (core/registration/image_registration.h),
// from the reference posture's label map and image. Each such posture also gets its propagated
// label map - the reference's bones carried by their poses onto its grid - kept in the file
// store with the poses, in the same transaction, for a lab member to check and correct. It is
// written with the label values an upload without labels= is read with (the hand's label
// table or mapping, else the default), so that the corrected map goes back as it came.
//
// This path runs on the worker's own threads whatever the server's executor: the Slurm
// executor registers point sets that ingest extracted from label maps, and these postures
// have none.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "core/registration/registration.h"
#include "server/service/executor/registration_executor.h"

namespace handkin {

struct JobContext;

// Registers `todo` (postures without labels) against `reference`, storing each batch as it is
// done through `store`; kCancelled when the job is. The reference has an image: the job says
// "reference-image-missing" before any work otherwise.
StatusOr<RegistrationCounts> RegisterImagePostures(JobContext& c, const PostureFiles& reference,
                                                   const std::vector<const PostureFiles*>& todo,
                                                   const RegistrationOptions& options,
                                                   const StorePosturePoses& store);

// Draws the propagated label maps of `postures` (image-only postures with poses and no map:
// a person reviewed one of their poses, which dropped the map drawn from the old ones) again
// from the poses stored now, and stores each with the posture unchanged and its poses still
// those it was drawn from; returns how many were stored. Needs the reference's label map only.
StatusOr<int64_t> RedrawPropagated(JobContext& c, const PostureFiles& reference,
                                   const std::vector<const PostureFiles*>& postures,
                                   const StorePosturePoses& store);

// The bytes of grey values (as float) one batch of RegisterImagePostures reads at once: a batch
// is as wide as the worker's threads and no wider than this allows, so that a worker of many
// threads does not read as many whole scans at once; never empty. (The searches' own buffers
// and the batch's propagated label maps come on top.)
inline constexpr int64_t kImageBatchBytes = int64_t{4} << 30;

// The batches `bytes` (one entry per posture's image, in order) are read in: [first, last)
// ranges of at most `max_count` postures and at most `max_bytes` together, each with at least
// one posture (an image larger than the budget is read alone).
std::vector<std::pair<size_t, size_t>> ImageBatches(const std::vector<int64_t>& bytes,
                                                    int64_t max_count, int64_t max_bytes);

// The units of work RegisterImagePostures reports progress in for `postures` postures (a
// search and its passes each), so that a job can place them after its other phases.
int64_t ImagePostureWorkUnits(int64_t postures, const RegistrationOptions& options);

}  // namespace handkin
