#include "raycurve/sim/spec.hpp"

#include <unistd.h>

#include <cctype>
#include <charconv>
#include <cstdio>
#include <vector>

#include "raycurve/sim/error.hpp"
#include "raycurve/text.hpp"

namespace raycurve::sim {

namespace {

// Largest cache accepted: 1 TiB. Larger sizes are refused rather than allocated.
constexpr uint64_t kMaxCacheBytes = uint64_t{1} << 40;
// Most ways per set: beyond this a set is searched too slowly to be useful; use "full" only for small caches.
constexpr uint64_t kMaxWays = uint64_t{1} << 20;

uint64_t parse_number(std::string_view s, std::string_view what, std::string_view spec,
                      std::string_view hint = {}) {
  uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  const bool digits_only = !s.empty() && ptr == s.data() + s.size();
  if (ec == std::errc::result_out_of_range && digits_only)
    throw SpecError("cache spec '" + std::string(spec) + "': " + std::string(what) + " '" + std::string(s) +
                    "' is too large");
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size())
    throw SpecError("cache spec '" + std::string(spec) + "': " + std::string(what) + " '" + std::string(s) +
                    "' is not a whole number" + std::string(hint));
  return v;
}

uint64_t parse_size_in(std::string_view text, std::string_view spec) {
  if (text.empty()) throw SpecError("cache spec '" + std::string(spec) + "': SIZE is empty");
  uint64_t mult = 1;
  switch (text.back()) {
    case 'K':
    case 'k':
      mult = uint64_t{1} << 10;
      break;
    case 'M':
    case 'm':
      mult = uint64_t{1} << 20;
      break;
    case 'G':
    case 'g':
      mult = uint64_t{1} << 30;
      break;
    default:
      break;
  }
  const std::string_view digits = mult == 1 ? text : text.substr(0, text.size() - 1);
  const uint64_t n = parse_number(digits, "SIZE", spec, " of bytes, with K, M or G if any");
  if (n == 0) throw SpecError("cache spec '" + std::string(spec) + "': SIZE is zero");
  if (n > kMaxCacheBytes / mult)
    throw SpecError("cache spec '" + std::string(spec) + "': SIZE " + std::string(text) +
                    " exceeds 1T, the largest cache accepted");
  return n * mult;
}

}  // namespace

const char* policy_name(Policy p) noexcept {
  switch (p) {
    case Policy::lru:
      return "lru";
    case Policy::plru:
      return "plru";
    case Policy::fifo:
      return "fifo";
    case Policy::random:
      return "random";
  }
  return "?";
}

std::optional<Policy> parse_policy(std::string_view name) noexcept {
  for (Policy p : {Policy::lru, Policy::plru, Policy::fifo, Policy::random})
    if (name == policy_name(p)) return p;
  return std::nullopt;
}

uint64_t parse_size(std::string_view text) {
  return parse_size_in(text, text);
}

LevelSpec parse_level_spec(std::string_view text) {
  const std::string spec(text);
  auto fail = [&spec](const std::string& why) -> SpecError {
    return SpecError("cache spec '" + spec + "': " + why +
                     " (expected NAME=SIZE:WAYS:LINE[:POLICY], e.g. L1=48K:12:64)");
  };
  const size_t eq = text.find('=');
  if (eq == std::string_view::npos) throw fail("no '='");
  LevelSpec s;
  s.name = std::string(text.substr(0, eq));
  if (s.name.empty()) throw fail("NAME is empty");
  for (char c : s.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      throw fail("NAME may hold letters, digits, '_', '-' and '.' only");
  const auto parts = split(text.substr(eq + 1), ':');
  if (parts.size() < 3 || parts.size() > 4) throw fail("wrong number of fields");
  s.size = parse_size_in(parts[0], spec);
  const uint64_t line = parse_number(parts[2], "LINE", spec);
  if (line == 0 || (line & (line - 1)) != 0) throw fail("LINE " + parts[2] + " is not a power of two");
  // A line number then stays below 2^63, clear of the all-ones mark of an empty way.
  if (line < 2) throw fail("LINE 1: lines are at least 2 bytes");
  if (line > s.size) throw fail("LINE is larger than SIZE");
  s.line = uint32_t(line);
  if (s.size % line != 0) throw fail("SIZE is not a whole number of lines");
  const uint64_t lines = s.size / line;
  if (parts[1] == "full") {
    s.fully_associative = true;
    if (lines > kMaxWays) throw fail("a fully associative cache may hold at most 2^20 lines");
    s.ways = uint32_t(lines);
  } else {
    const uint64_t ways = parse_number(parts[1], "WAYS", spec);
    if (ways == 0) throw fail("WAYS is zero");
    if (ways > lines)
      throw fail("WAYS " + std::to_string(ways) + " exceeds the " + std::to_string(lines) +
                 " lines of the cache");
    if (ways > kMaxWays) throw fail("WAYS above 2^20");
    if (lines % ways != 0)
      throw fail("SIZE does not divide into sets: " + std::to_string(lines) +
                 " lines are not a multiple of " + std::to_string(ways) + " ways");
    s.ways = uint32_t(ways);
    s.fully_associative = ways == lines;
  }
  if (parts.size() == 4) {
    const std::optional<Policy> p = parse_policy(parts[3]);
    if (!p) throw fail("unknown POLICY '" + std::string(parts[3]) + "' (lru, plru, fifo or random)");
    s.policy = *p;
  }
  return s;
}

std::string size_text(uint64_t b) {
  if (b != 0 && b % (uint64_t{1} << 30) == 0) return std::to_string(b >> 30) + "G";
  if (b != 0 && b % (uint64_t{1} << 20) == 0) return std::to_string(b >> 20) + "M";
  if (b != 0 && b % (uint64_t{1} << 10) == 0) return std::to_string(b >> 10) + "K";
  return std::to_string(b);
}

std::string to_string(const LevelSpec& s) {
  return s.name + "=" + size_text(s.size) + ":" +
         (s.fully_associative && s.sets() == 1 ? std::string("full") : std::to_string(s.ways)) + ":" +
         std::to_string(s.line) + ":" + policy_name(s.policy);
}

uint64_t physical_memory_bytes() noexcept {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : 0;
}

void check_memory(uint64_t bytes, const std::string& what, uint64_t limit) {
  if (limit == 0 || bytes <= limit) return;
  const auto gib = [](uint64_t b) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f GiB", double(b) / double(uint64_t{1} << 30));
    return std::string(text);
  };
  throw SpecError(what + ": " + gib(bytes) + " of state to simulate, more than this machine's " + gib(limit) +
                  " of memory");
}

}  // namespace raycurve::sim
