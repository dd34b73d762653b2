// Small rotation helpers templated for Ceres Jets as for doubles; 3x3 matrices row-major.
// Shared by the fits' cost functions (rotation_fit.cc, joint_refinement.cc, chain_fit.cc).
#pragma once

#include <ceres/rotation.h>

#include <cmath>

namespace handkin::jet {

// eq. 10, row-major, for Jets as for doubles.
template <typename T>
void Rot(const T* a, const T& q, T* r) {
  using std::cos;
  using std::sin;
  const T c = cos(q), s = sin(q), cp = T(1.0) - c;
  r[0] = c + cp * a[0] * a[0];
  r[1] = cp * a[0] * a[1] - a[2] * s;
  r[2] = cp * a[0] * a[2] + a[1] * s;
  r[3] = cp * a[0] * a[1] + a[2] * s;
  r[4] = c + cp * a[1] * a[1];
  r[5] = cp * a[1] * a[2] - a[0] * s;
  r[6] = cp * a[0] * a[2] - a[1] * s;
  r[7] = cp * a[1] * a[2] + a[0] * s;
  r[8] = c + cp * a[2] * a[2];
}

template <typename T>
void Multiply(const T* a, const T* b, T* c) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    }
  }
}

// The rotation vector of R^T M, scaled: its length is sqrt(w) angdist(R, M).
template <typename T>
void RotationResidual(const T* r, const double* measured, double scale, T* residual) {
  T m[9];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      m[3 * i + j] = r[i] * measured[j] + r[3 + i] * measured[3 + j] + r[6 + i] * measured[6 + j];
    }
  }
  ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(static_cast<const T*>(m)), residual);
  for (int i = 0; i < 3; ++i) residual[i] *= scale;
}

// Axes from the parameter block: columns of a quaternion's rotation, or unit vectors as they are.
template <bool kFrame, typename T>
void AxesOf(const T* p, int count, T axes[3][3]) {
  if constexpr (kFrame) {
    T r[9];
    ceres::QuaternionToRotation(p, r);  // row-major
    for (int k = 0; k < count; ++k) {
      for (int i = 0; i < 3; ++i) axes[k][i] = r[3 * i + k];
    }
  } else {
    for (int k = 0; k < count; ++k) {
      for (int i = 0; i < 3; ++i) axes[k][i] = p[3 * k + i];
    }
  }
}

}  // namespace handkin::jet
