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

// The units of work RegisterImagePostures reports progress in for `postures` postures (a
// search and its passes each), so that a job can place them after its other phases.
int64_t ImagePostureWorkUnits(int64_t postures, const RegistrationOptions& options);

}  // namespace handkin
