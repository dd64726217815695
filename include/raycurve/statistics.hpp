// Summary statistics the reports quote.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace raycurve {

// The median (the mean of the middle two for an even count); NaN for no values.
inline double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + long(n / 2), v.end());
  const double upper = v[n / 2];
  if (n % 2) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + long(n / 2)) + upper);
}

}  // namespace raycurve
