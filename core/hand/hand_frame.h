// The hand's anatomical directions in the scanner frame of the reference posture: what turns
// joint axes into flexion and abduction with the signs of the paper's Section III-D.
#pragma once

#include <Eigen/Core>

namespace handkin {

// Orthonormal; for a right hand radial = distal x palmar, for a left hand the opposite.
struct HandFrame {
  Eigen::Vector3d distal = Eigen::Vector3d::UnitY();  // along the extended fingers
  Eigen::Vector3d palmar = Eigen::Vector3d::UnitZ();  // out of the palm
  Eigen::Vector3d radial = Eigen::Vector3d::UnitX();  // toward the thumb
};

}  // namespace handkin
