// Text helpers shared by the simulator's parsers (private to raycurve::sim).
#pragma once

#include <cstdio>
#include <string>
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

// `s` as a one-line message may show it: bytes outside printable ASCII written \xNN, and cut after
// `most` bytes of it with "..." (a field of a damaged file may be a megabyte of anything).
inline std::string shown(std::string_view s, size_t most = 40) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < most; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (s.size() > most) out += "...";
  return out;
}

}  // namespace raycurve::sim::detail
