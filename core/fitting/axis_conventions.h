// Which coordinate of a fitted joint is flexion, abduction or rotation, and which way is
// positive - so that ranges of motion read as in the paper's Section III-D (flexion positive
// toward the palm, extension negative; abduction positive toward the thumb's side).
//
// A fit knows axes only up to sign and order. The hand's directions come from the data: the
// distal direction from metacarpal to proximal-phalanx centroids, the radial one from MC5's
// centroid toward MC2's, and the palmar side from the motion itself - fingers flex far more
// toward the palm than they extend, so the side the phalanges mostly turn to is palmar. This
// needs no knowledge of whether the hand is a left or a right one.
#pragma once

#include <vector>

#include "core/fitting/joint_fit.h"
#include "core/fitting/pose_set.h"
#include "core/hand/hand_frame.h"
#include "core/kinematics/motion_role.h"

namespace handkin {

HandFrame EstimateHandFrame(const PoseSet& poses);

// The long direction (proximal to distal) of a joint's distal bone in the reference posture:
// from its centroid toward its own child's, or from the parent's centroid if it has none.
// IMC joints use the hand's distal direction.
Eigen::Vector3d JointLongDirection(const PoseSet& poses, Joint joint, const HandFrame& frame);

// The directions a joint's roles and signs are read in: `palmar` is where flexion carries the
// distal bone, `radial` where abduction does. The hand's frame, except for the thumb, which
// flexes toward the palm's centre (the mean of the MC2-MC5 centroids) and whose CMC abducts
// out of the palm's plane, toward the hand's palmar side (so the result need not be
// orthonormal).
HandFrame JointFrame(const PoseSet& poses, Joint joint, const HandFrame& frame);

// Gives each coordinate of `fit` a role - a hinge's is flexion, a two-coordinate joint's are
// flexion and abduction, assigned to the axes nearest to their ideal directions (flexion
// about the radio-ulnar line, abduction about the palmar one, rotation about the long
// direction) - and flips axes so that positive angles are flexion, abduction and
// rotation by the right-hand rule about `long_direction`. Angles and coupling are negated
// with the axes they belong to, so the modelled motion is unchanged. Returns one role per
// coordinate.
std::vector<MotionRole> OrientAxes(JointTypeFitResult& fit, const Eigen::Vector3d& long_direction,
                                   const HandFrame& frame);

}  // namespace handkin
