// A parametrisation of rotations that is consistent for clustering (Hillenbrand 2007).
//
// The Haar measure on SO(3) has density (1 - cos t) / pi over the rotation angle t, so the map
//   r = [(t - sin t) / pi]^(1/3) * n      (n the unit axis)
// sends uniformly random rotations to a uniform density in the unit ball. Random (wrong) pose
// hypotheses then spread evenly, and a density peak means agreement, not a coordinate
// artefact; the plain rotation vector t * n would crowd random hypotheses near the origin.
#pragma once

#include <Eigen/Core>

namespace handkin {

// |r| <= 1; the identity maps to 0, half turns to the unit sphere.
Eigen::Vector3d HaarBallFromRotation(const Eigen::Matrix3d& rotation);
// The inverse; |r| beyond 1 is treated as 1.
Eigen::Matrix3d RotationFromHaarBall(const Eigen::Vector3d& r);

}  // namespace handkin
