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

// How fast each pass of a round robin ran, given seconds[e][r], experiment e's time in pass r (every
// experiment timed once per pass, in turn): pass r's factor is the median over the experiments of
// seconds[e][r] / median(seconds[e]). A machine that slowed down by 30% during pass 2 gives that pass
// 1.3 whatever the experiments cost. Experiments without pass r, with a median (of their finite times) that
// is not positive, or with a time that is not finite, are left out of it; a pass none of them has gets NaN.
inline std::vector<double> pass_factors(const std::vector<std::vector<double>>& seconds) {
  size_t passes = 0;
  for (const auto& s : seconds) passes = std::max(passes, s.size());
  std::vector<std::vector<double>> ratios(passes);
  for (const auto& s : seconds) {
    std::vector<double> finite;
    for (double x : s)
      if (std::isfinite(x)) finite.push_back(x);
    const double m = median(std::move(finite));
    if (!(m > 0) || !std::isfinite(m)) continue;
    for (size_t r = 0; r < s.size(); ++r)
      if (std::isfinite(s[r])) ratios[r].push_back(s[r] / m);
  }
  std::vector<double> out;
  for (auto& r : ratios) out.push_back(median(std::move(r)));
  return out;
}

}  // namespace raycurve
