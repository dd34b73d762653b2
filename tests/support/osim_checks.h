// Test-side readers of the .osim export: a structural validator (issue 6's list) and a
// composer that poses the model as OpenSim defines its frames and joints, independent of the
// exporter's code.
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <set>
#include <string>
#include <vector>

#include "core/export/osim_model.h"
#include "core/geometry/rigid_transform.h"
#include "core/phantom/phantom.h"

namespace handkin::testing {

// Problems found, one line each; empty when the document is valid. `files` are the bundle's
// paths relative to the model's folder ("Geometry/MC2.vtp"); nullptr skips the mesh check.
std::vector<std::string> ValidateOsim(const std::string& xml, const std::set<std::string>* files);

// Every body's frame in Ground (metres) for the given coordinate values (radians; missing
// ones 0), composing PhysicalOffsetFrames (X-Y-Z body-fixed Euler angles), PinJoint (Z
// rotation), WeldJoint and CustomJoint (body-fixed rotations, then translations).
std::map<std::string, RigidTransform> PoseOsim(const std::string& xml,
                                               const std::map<std::string, double>& coordinates);

// The coordinate names of the document and their ranges (radians).
std::map<std::string, std::pair<double, double>> OsimCoordinates(const std::string& xml);

// Every entry of a zip file: name -> bytes (test failures when unreadable).
std::map<std::string, std::string> ReadZip(const std::string& path);

// A model JSON (docs/design.md's shape, the fields the exporter reads) of the phantom's truth:
// its joint axes, coordinates named <JOINT>_<role>, ranges, centroids, the default frame.
nlohmann::json TruthModelJson(const PhantomTruth& truth);

// A model document read as the service reads it (ModelFromJson, then KinematicsOf).
StatusOr<ModelKinematics> KinematicsFromJson(const nlohmann::json& model);
// The .osim document of a model document.
StatusOr<std::string> OsimXmlOf(const nlohmann::json& model, const OsimModelOptions& options);

}  // namespace handkin::testing
