// Small rotation helpers templated for Ceres Jets as for doubles; 3x3 matrices row-major.
#pragma once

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

}  // namespace handkin::jet
