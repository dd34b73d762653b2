// Closed-form joint estimates from the same relative motions, for comparison with the fitted
// axes (and as a sanity check on them):
//   SARA  (symmetrical axis of rotation approach, Ehrig et al. 2007) - a hinge's axis as the
//         line of points that every relative motion leaves in place, in the least-squares sense;
//   SCoRE (symmetrical centre of rotation estimation, Ehrig et al. 2006) - the point that
//         every relative motion leaves in place, for ball-like joints.
// With the proximal bone as the frame, both reduce to min sum_j w_tj |(R_j - I) x + T_j|^2 over
// the points x, R_j x + T_j being the distal bone's motion in posture j: SCoRE solves it for
// one point, SARA takes the direction it cannot resolve (the smallest singular vector) as the
// axis.
#pragma once

#include "core/fitting/joint_observations.h"
#include "core/kinematics/joint_axes.h"

namespace handkin {

// The axis point is the one nearest the joint's reference point (between the centroids).
JointAxis SaraAxis(const JointObservations& obs);
Eigen::Vector3d ScoreCentre(const JointObservations& obs);

}  // namespace handkin
