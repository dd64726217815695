#include "raycurve/sim/sweep.hpp"

#include <algorithm>
#include <bit>
#include <map>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/spec.hpp"
#include "text.hpp"

namespace raycurve::sim {

namespace {

uint64_t number(const std::string& s, const std::string& what, const std::string& spec) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 12)
    throw SpecError("sweep '" + spec + "': " + what + " '" + s + "' is not a whole number");
  return std::stoull(s);
}

}  // namespace

SweepSpec parse_sweep(const std::string& text) {
  SweepSpec spec;
  spec.line = 0;
  std::string key;
  std::map<std::string, std::vector<std::string>> values;
  for (const std::string_view piece : detail::split(text, ',')) {
    const std::string token(piece);
    const size_t eq = token.find('=');
    if (eq != std::string::npos) {
      key = token.substr(0, eq);
      if (key != "sizes" && key != "ways" && key != "line")
        throw SpecError("sweep '" + text + "': unknown key '" + key + "' (expected sizes=, ways= and line=)");
      if (values.count(key)) throw SpecError("sweep '" + text + "': " + key + " given twice");
      values[key].push_back(token.substr(eq + 1));
    } else {
      if (key.empty()) throw SpecError("sweep '" + text + "': expected sizes=..., ways=..., line=...");
      values[key].push_back(token);
    }
  }
  for (const char* k : {"sizes", "ways", "line"})
    if (!values.count(k)) throw SpecError("sweep '" + text + "': " + k + "= is missing");
  for (const std::string& v : values["sizes"]) {
    const size_t dots = v.find("..");
    if (dots != std::string::npos) {
      const uint64_t lo = parse_size(v.substr(0, dots)), hi = parse_size(v.substr(dots + 2));
      if (lo > hi) throw SpecError("sweep '" + text + "': size range " + v + " runs backwards");
      for (uint64_t s = lo; s <= hi; s *= 2) spec.sizes.push_back(s);
    } else {
      spec.sizes.push_back(parse_size(v));
    }
  }
  for (const std::string& v : values["ways"]) {
    const uint64_t w = number(v, "ways", text);
    if (w == 0 || w > 4096) throw SpecError("sweep '" + text + "': ways " + v + " not in 1..4096");
    spec.ways.push_back(uint32_t(w));
  }
  if (values["line"].size() != 1) throw SpecError("sweep '" + text + "': line= takes one value");
  const uint64_t line = number(values["line"][0], "line", text);
  if (line < 2 || !std::has_single_bit(line) || line > (1u << 20))
    throw SpecError("sweep '" + text + "': line " + values["line"][0] +
                    " is not a power of two from 2 to 1M");
  spec.line = uint32_t(line);
  return spec;
}

LruSweep::LruSweep(const SweepSpec& spec) : spec_(spec), shift_(unsigned(std::countr_zero(spec.line))) {
  if (spec.sizes.empty() || spec.ways.empty())
    throw SpecError("a sweep needs at least one size and one way count");
  if (!std::has_single_bit(spec.line) || spec.line < 2)
    throw SpecError("sweep line size must be a power of two >= 2");
  std::map<uint64_t, uint32_t> depth;  // set count -> deepest associativity asked for
  for (uint64_t size : spec.sizes)
    for (uint32_t ways : spec.ways) {
      const uint64_t per_set = uint64_t{ways} * spec.line;
      if (size % per_set != 0 || size < per_set)
        throw SpecError("sweep: " + std::to_string(size) + " bytes do not divide into sets of " +
                        std::to_string(ways) + " ways of " + std::to_string(spec.line) + "-byte lines");
      uint32_t& d = depth[size / per_set];
      d = std::max(d, ways);
    }
  for (const auto& [sets, d] : depth) {
    Group g{sets, std::has_single_bit(sets), d, {}, {}};
    g.stacks.assign(sets * d, ~uint64_t{0});
    g.histogram.assign(d + 1, 0);
    groups_.push_back(std::move(g));
  }
  for (size_t i = 0; i < groups_.size(); ++i) {
    groups_[i].refined_by_rest = true;
    for (size_t j = i + 1; j < groups_.size(); ++j)
      if (groups_[j].sets % groups_[i].sets != 0) groups_[i].refined_by_rest = false;
  }
}

uint32_t LruSweep::Group::access(uint64_t* s, uint64_t line) {
  if (s[0] == line) {  // most recent already: nothing moves
    ++histogram[0];
    return 0;
  }
  uint32_t d = 1;
  while (d < depth && s[d] != line) ++d;
  ++histogram[d];
  // Move to the front: shift the more recent ones down by one (the deepest falls off on a miss).
  const uint32_t from = d < depth ? d : depth - 1;
  for (uint32_t i = from; i > 0; --i) s[i] = s[i - 1];
  s[0] = line;
  return d;
}

std::vector<SweepResult> LruSweep::results() const {
  std::vector<SweepResult> out;
  for (uint64_t size : spec_.sizes)
    for (uint32_t ways : spec_.ways) {
      const uint64_t sets = size / (uint64_t{ways} * spec_.line);
      const Group& g =
          *std::find_if(groups_.begin(), groups_.end(), [&](const Group& x) { return x.sets == sets; });
      uint64_t hits = repeats_;
      for (uint32_t d = 0; d < ways; ++d) hits += g.histogram[d];
      out.push_back({size, ways, spec_.line, sets, accesses_, hits, accesses_ - hits});
    }
  return out;
}

}  // namespace raycurve::sim
