// The command line's reports against a phantom's truth.
#pragma once

#include "core/fitting/model.h"
#include "core/phantom/phantom.h"

namespace handkin::cli {

// A model (handkin fit, GET /v1/models/{model}) against the truth: per joint the true
// and the selected type, and the worst of its axes' direction and offset errors, each fitted
// axis against the true axis nearest in direction (a simpler type has fewer axes; the type
// column says so).
void PrintModelAgainstTruth(const Model& model, const PhantomTruth& truth);

}  // namespace handkin::cli
