#include "raycurve/text.hpp"

#include <charconv>
#include <cstdio>

namespace raycurve {

namespace {

void append_hex(std::string& out, unsigned char c) {
  char hex[8];
  std::snprintf(hex, sizeof hex, "\\x%02x", c);
  out += hex;
}

// A plain decimal number filling `s`.
std::optional<uint64_t> decimal(std::string_view s) {
  uint64_t v = 0;
  if (s.empty() || s.front() < '0' || s.front() > '9') return std::nullopt;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

std::vector<std::string> split(std::string_view s, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t end = s.find(sep, start);
    parts.emplace_back(s.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

std::string shown(std::string_view s, size_t most) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < most; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f)
      out += char(c);
    else
      append_hex(out, c);
  }
  if (s.size() > most) out += "...";
  return out;
}

std::string one_line(std::string_view s) {
  std::string line;
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '\n' || c == '\r' || c == '\t')
      line += ' ';
    else if (c < 0x20 || c == 0x7f)
      append_hex(line, c);
    else
      line += ch;
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  return line;
}

std::optional<ShardIndex> parse_shard(std::string_view s) {
  const size_t slash = s.find('/');
  if (slash == std::string_view::npos) return std::nullopt;
  const auto index = decimal(s.substr(0, slash)), count = decimal(s.substr(slash + 1));
  if (!index || !count || *count == 0 || *index >= *count) return std::nullopt;
  return ShardIndex{*index, *count};
}

}  // namespace raycurve
