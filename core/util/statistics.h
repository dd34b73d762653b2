// Small descriptive statistics used by reports, benchmarks and tests.
#pragma once

#include <vector>

namespace handkin {

// The q-quantile (0 <= q <= 1) by the nearest-rank rule: element floor(q * n) of the sorted
// values (the largest for q = 1). NaN for no values.
double Percentile(std::vector<double> values, double q);

// NaN for no values.
double Mean(const std::vector<double>& values);

}  // namespace handkin
