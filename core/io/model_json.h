// docs/design.md's model JSON: what `GET /v1/models/{model}` returns and `handkin fit --json`
// prints. Angles in degrees, positions in mm, axes in the scanner frame of the reference
// posture (eqs. 9-15) and, under "in_parent", in the parent bone's frame: origin at the
// parent's centroid, x radial, y distal, z = x cross y (palmar for a right hand, dorsal for
// a left one), from the hand frame the fit estimated ("frame").
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/fitting/hand_fit.h"
#include "core/fitting/model.h"
#include "core/util/status.h"

namespace handkin {

// The model record as its document, and back. ModelFromJson(ModelJson(m)) is `m`; it reads any
// document of the shape (docs/schemas/ model.schema.json), members the record has not are ignored,
// and kInvalidArgument "model-invalid" names the first member of another shape. The parts a fit
// does not always have (limits, frame, candidates, chains, ...) may be absent.
nlohmann::json ModelJson(const Model& model);
StatusOr<Model> ModelFromJson(const nlohmann::json& document);

// A joint's axes as the document lists them: [{direction, point_mm, in_parent: {direction,
// point_mm}, uncertainty: {direction_deg_95, position_mm_95, method, resamples} | null}] (the
// report lists them the same way). `uncertainty`: one per axis, or empty (null for each).
nlohmann::json AxesJson(const std::vector<JointAxis>& axes, const std::vector<JointAxis>& in_parent,
                        const std::vector<AxisUncertainty>& uncertainty);

// [{posture, rot_deg, trans_mm, reason}]: the postures a joint's fit left out (joint_fit.h).
nlohmann::json LeftOutJson(const std::vector<LeftOutPosture>& left_out);
// ["1a", "2cia"]
nlohmann::json JointTypesJson(const std::vector<JointType>& types);

// A fit request as the API takes it: {"preset": "simple"|"intermediate"|"complex"} or
// {"rot_limit_deg", "trans_limit_mm"} (default: intermediate), {"joint_types": {"MCP3":
// "2oia"}} pins, {"bootstrap_resamples": 0-1000} (default 200; 0: no axis uncertainty) and
// {"outlier_test": true|false} (default true; joint_fit.h) and {"selection": "limits" |
// "loocv" | "bic"} (default limits; type_selection.h).
// kInvalidArgument ("fit-options-invalid", "preset-unknown") for anything else. `normalized`, if
// given, receives the request as stored with its job (preset made explicit), which this function
// reads back to the same options.
StatusOr<HandFitOptions> FitOptionsFromJson(const nlohmann::json& request,
                                            nlohmann::json* normalized = nullptr);

// POST /v1/models/{model}/pose: {"coordinates": {"MCP2_flexion": 30, ...}} (degrees; missing
// ones 0, MC2 fixed) -> {"poses": [the pose of every bone the model has a centroid of,
// docs/design.md's shape]}.
StatusOr<nlohmann::json> ModelPoseJson(const ModelKinematics& model, const nlohmann::json& request);

}  // namespace handkin
