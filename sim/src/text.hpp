// Text helpers shared by the simulator's parsers (private to raycurve::sim).
#pragma once

#include <string_view>
#include <vector>

namespace raycurve::sim::detail {

// The pieces of `s` between separators, empty pieces included: "a,,b" -> {"a", "", "b"}.
inline std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  size_t start = 0;
  while (true) {
    const size_t end = s.find(sep, start);
    parts.push_back(s.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

}  // namespace raycurve::sim::detail
