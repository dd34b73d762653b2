#include "core/util/statistics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace handkin {

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return NAN;
  const size_t k =
      std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return NAN;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

}  // namespace handkin
