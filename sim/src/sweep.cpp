#include "raycurve/sim/sweep.hpp"

#include <algorithm>
#include <bit>
#include <map>
#include <type_traits>

#include "lanes.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/sim/spec.hpp"
#include "raycurve/text.hpp"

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
  for (const std::string& token : split(text, ',')) {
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
      if (lo == 0 || hi % lo != 0 || !std::has_single_bit(hi / lo))
        throw SpecError(
            "sweep '" + text + "': size range " + v +
            " does not double from its first size to its last (e.g. 1K..512K, or list the sizes)");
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
        throw SpecError(std::to_string(size) + " bytes do not divide into sets of " + std::to_string(ways) +
                        " ways of " + std::to_string(spec.line) + "-byte lines");
      uint32_t& d = depth[size / per_set];
      d = std::max(d, ways);
    }
  uint64_t bytes = 0;
  for (const auto& [sets, d] : depth) bytes += sets * d * sizeof(uint64_t);
  check_memory(bytes, "sweep up to " + size_text(*std::max_element(spec.sizes.begin(), spec.sizes.end())) +
                          " with " + std::to_string(spec.line) + "-byte lines");
  for (const auto& [sets, d] : depth) {
    Group g{sets, std::has_single_bit(sets), d, {}, {}};
    g.stacks.assign(sets * d, ~uint64_t{0});
    g.histogram.assign(d + 1, 0);
    groups_.push_back(std::move(g));
  }
  pending_.assign(1 + kBatch + 8, 0);  // room for a last vector store past kBatch - 1
  pending_[0] = ~uint64_t{0};          // no line before the first (a line number is below 2^63)
  cursor_ = pending_.data() + 1;
  batch_end_ = cursor_ + kBatch;
  for (size_t i = 0; i < groups_.size(); ++i) {
    groups_[i].refined_by_rest = true;
    for (size_t j = i + 1; j < groups_.size(); ++j)
      if (groups_[j].sets % groups_[i].sets != 0) groups_[i].refined_by_rest = false;
  }
}

namespace {

// Counts of one batch by distance, packed: 16-bit field i counts the accesses at a distance under i + 1
// (a batch has fewer than 2^16 lines), so that an access costs one addition whatever its distance.
template <uint32_t D>
constexpr uint64_t kEveryField = D == 1   ? 0x1
                                 : D == 2 ? 0x10001
                                          : 0x0001000100010001;

// One access to a stack of a fixed depth D <= 4 (most recent first): moves the line to the front and
// counts it in `below`. Returns whether the line was already the most recent, when nothing moves. Slot i
// takes its predecessor's line unless the line was found above it. The compiler turns these into
// branches, which is what makes it fast: a predicted branch lets the next access to the same set go
// ahead without waiting on this one's loads, where a branch-free update (tried) chained every access of
// a set to the one before and ran 2.5x slower.
template <uint32_t D>
inline bool stack_access(uint64_t* s, uint64_t line, uint64_t& below) {
  static_assert(D == 1 || D == 2 || D == 4);
  if (s[0] == line) {
    below += kEveryField<D>;
    return true;
  }
  uint64_t t[D];
  bool at[D];
  for (uint32_t i = 0; i < D; ++i) t[i] = s[i], at[i] = t[i] == line;
  bool above = false;  // found in a slot before i
  for (uint32_t i = 1; i < D; ++i) {
    above = above || at[i - 1];
    s[i] = above ? t[i] : t[i - 1];
  }
  s[0] = line;
  uint32_t d = D;
  for (uint32_t i = D; i-- > 1;)
    if (at[i]) d = i;
  below += d < D ? kEveryField<D> << (16 * d) : 0;
  return false;
}

// The histogram from one batch's packed counts of n accesses: field i - field i-1 at distance exactly
// i; the rest missed.
template <uint32_t D>
void add_histogram(std::vector<uint64_t>& hist, uint64_t below, uint64_t n) {
  uint64_t prev = 0;
  for (uint32_t i = 0; i < D; ++i) {
    const uint64_t field = (below >> (16 * i)) & 0xffff;
    hist[i] += field - prev, prev = field;
  }
  hist[D] += n - prev;
}

}  // namespace

uint64_t* LruSweep::Group::stack_of(uint64_t line) {
  return stacks.data() + (pow2 ? (line & (sets - 1)) : line % sets) * depth;
}

template <uint32_t D, bool Pow2>
size_t LruSweep::Group::run_fixed(uint64_t* lines, size_t n, bool drop) {
  static_assert(kBatch + 8 < (1u << 16));
  uint64_t below = 0;
  uint64_t* const st = stacks.data();
  const uint64_t mask = sets - 1, count = sets;
  size_t out = 0;
  for (size_t k = 0; k < n; ++k) {
    const uint64_t line = lines[k];
    const bool first = stack_access<D>(st + (Pow2 ? (line & mask) : line % count) * D, line, below);
    lines[out] = line;
    out += (!drop || !first) ? 1 : 0;
  }
  add_histogram<D>(histogram, below, n);
  visits += n;
  return out;
}

template <uint32_t D1, uint32_t D2>
size_t LruSweep::Group::run_pair(Group& next, uint64_t* lines, size_t n, bool drop, uint64_t* dropped_here) {
  static_assert(kBatch + 8 < (1u << 16));
  uint64_t below1 = 0, below2 = 0;
  uint64_t* const st1 = stacks.data();
  uint64_t* const st2 = next.stacks.data();
  const uint64_t mask1 = sets - 1, mask2 = next.sets - 1;
  size_t out = 0;
  uint64_t seen2 = 0;
  for (size_t k = 0; k < n; ++k) {
    const uint64_t line = lines[k];
    if (stack_access<D1>(st1 + (line & mask1) * D1, line, below1)) continue;  // also first in `next`
    ++seen2;
    const bool first = stack_access<D2>(st2 + (line & mask2) * D2, line, below2);
    lines[out] = line;
    out += (!drop || !first) ? 1 : 0;
  }
  add_histogram<D1>(histogram, below1, n);
  add_histogram<D2>(next.histogram, below2, seen2);
  visits += n, next.visits += seen2;
  *dropped_here = n - seen2;
  return out;
}

size_t LruSweep::Group::run(uint64_t* lines, size_t n, bool drop) {
  switch (depth) {
    case 1:
      return pow2 ? run_fixed<1, true>(lines, n, drop) : run_fixed<1, false>(lines, n, drop);
    case 2:
      return pow2 ? run_fixed<2, true>(lines, n, drop) : run_fixed<2, false>(lines, n, drop);
    case 4:
      return pow2 ? run_fixed<4, true>(lines, n, drop) : run_fixed<4, false>(lines, n, drop);
    default:
      break;
  }
  visits += n;
  size_t out = 0;
  for (size_t k = 0; k < n; ++k) {
    const uint64_t line = lines[k];
    uint64_t* s = stack_of(line);
    uint32_t d = 0;
    while (d < depth && s[d] != line) ++d;
    for (uint32_t i = d < depth ? d : depth - 1; i > 0; --i) s[i] = s[i - 1];
    s[0] = line;
    ++histogram[d];
    lines[out] = line;
    out += (!drop || d != 0) ? 1 : 0;
  }
  return out;
}

bool LruSweep::Group::pairs_with(const Group& next) const {
  auto fixed = [](uint32_t d) { return d == 1 || d == 2 || d == 4; };
  return refined_by_rest && pow2 && next.pow2 && fixed(depth) && fixed(next.depth);
}

size_t LruSweep::Group::run_with(Group& next, uint64_t* lines, size_t n, bool drop, uint64_t* dropped_here) {
  // Every combination of the fixed depths, so that both stacks' updates are unrolled.
  const auto pick = [&](auto d1) -> size_t {
    constexpr uint32_t D1 = decltype(d1)::value;
    switch (next.depth) {
      case 1:
        return run_pair<D1, 1>(next, lines, n, drop, dropped_here);
      case 2:
        return run_pair<D1, 2>(next, lines, n, drop, dropped_here);
      default:
        return run_pair<D1, 4>(next, lines, n, drop, dropped_here);
    }
  };
  switch (depth) {
    case 1:
      return pick(std::integral_constant<uint32_t, 1>{});
    case 2:
      return pick(std::integral_constant<uint32_t, 2>{});
    default:
      return pick(std::integral_constant<uint32_t, 4>{});
  }
}

#if defined(__AVX2__)
namespace {
// The lines of addresses[0, n), eight reads at a time, each kept at *cursor where it differs from the line
// before (`previous`); `count` counts the reads, and `full(cursor, count)` hands the batch on once the
// cursor reaches `end`. Returns how many reads it took: it stops before eight reads of which one spans two
// lines.
template <class Full>
RAYCURVE_SIM_AVX512 size_t gather8(const uint64_t* addresses, size_t n, uint32_t size, unsigned shift,
                                   const uint64_t* end, uint64_t*& cursor_ref, uint64_t& previous_ref,
                                   uint64_t& count_ref, Full&& full) {
  uint64_t* cursor = cursor_ref;
  uint64_t previous = previous_ref, count = count_ref;
  const __m512i minus = _mm512_set1_epi64(int64_t{size - 1});
  const __m512i by = _mm512_set1_epi64(int64_t{shift});
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m512i v = _mm512_loadu_si512(addresses + i);
    __m512i f;
    if (!detail::lines8(v, minus, by, &f)) [[unlikely]]
      break;
    // Lane j's predecessor: lane j - 1, or the line before these eight for lane 0.
    const __m512i before = _mm512_mask_blend_epi64(
        1, _mm512_maskz_permutexvar_epi64(0xff, _mm512_set_epi64(6, 5, 4, 3, 2, 1, 0, 0), f),
        _mm512_set1_epi64(int64_t(previous)));
    const __mmask8 fresh = _mm512_cmpneq_epu64_mask(f, before);
    _mm512_storeu_si512(cursor, _mm512_maskz_compress_epi64(fresh, f));
    cursor += std::popcount(unsigned{fresh});
    previous = addresses[i + 7] >> shift;
    count += 8;
    if (cursor >= end) [[unlikely]]
      full(cursor, count);
  }
  cursor_ref = cursor;
  previous_ref = previous;
  count_ref = count;
  return i;
}
}  // namespace
#endif

void LruSweep::reads(const uint64_t* addresses, size_t n, uint32_t size) {
  if (size == 0) return;
  const unsigned shift = shift_;
  // Here the repeats are dropped as the lines are gathered (flush() then has none to look for): each line
  // compared with the one stored before it, pending_[0] where the batch is empty.
  uint64_t* cursor = cursor_;
  uint64_t* const end = batch_end_;
  uint64_t previous = cursor[-1], count = 0;
  uint64_t* kept_from = cursor;  // this call's lines since the last flush begin here
  const auto flush_when_full = [&] {
    if (cursor >= end) [[unlikely]] {
      cursor_ = cursor;
      batched_entries_ += uint64_t(cursor - kept_from);
      batched_accesses_ += count;
      count = 0;
      flush();
      cursor = kept_from = cursor_;
    }
  };
  // Branch-free: the line is always written and kept only when it is new. With the one-line case apart,
  // 2.5-5% faster in batches than a branch on the repeat, whose outcome the trace makes hard to predict.
  const auto keep = [&](uint64_t line) {
    ++count;
    *cursor = line;
    cursor += line != previous ? 1 : 0;
    previous = line;
    flush_when_full();
  };
  const auto each_line = [&](uint64_t address) {
    const uint64_t end = address + (size - 1) < address ? ~uint64_t{0} : address + (size - 1);
    const uint64_t first = address >> shift, last = end >> shift;
    for (uint64_t line = first;; ++line) {
      keep(line);
      if (line == last) break;
    }
  };
  size_t i = 0;
#if defined(__AVX2__)
  // Eight reads at a time where the CPU has AVX-512, and none of them spans two lines: their lines, those
  // that differ from the line before, compressed into the batch with one store (the register form: a
  // compressing store to memory is slow on some cores). Gathering runs 2.2-2.5x faster than one read at a
  // time, which takes 7-9% off the thesis sweep in batches (medians of 9 paired runs on the image-order,
  // rendered and brain traces).
#if defined(__AVX512F__)
  constexpr bool wide = true;
#else
  const bool wide = detail::g_sim_avx512;
#endif
  if (wide) {
    while (i + 8 <= n) {
      i += gather8(addresses + i, n - i, size, shift, end, cursor, previous, count,
                   [&](uint64_t*& c, uint64_t& k) {
                     cursor = c;
                     count = k;
                     flush_when_full();
                     c = cursor;
                     k = count;
                   });
      if (i + 8 > n) break;
      for (size_t j = i; j < i + 8; ++j) each_line(addresses[j]);  // one of them spans two lines
      i += 8;
    }
  }
  // Elsewhere four reads at a time, the new lines packed by a permute (lanes.hpp).
  const __m256i minus = _mm256_set1_epi64x(int64_t{size - 1});
  const __m128i by = _mm_cvtsi32_si128(int(shift));
  for (; i + 4 <= n; i += 4) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(addresses + i));
    __m256i f;
    if (!detail::lines4(v, minus, by, &f)) [[unlikely]] {
      for (size_t j = i; j < i + 4; ++j) each_line(addresses[j]);
      continue;
    }
    const unsigned fresh = detail::new_lines4(f, _mm256_set1_epi64x(int64_t(previous)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cursor), detail::pack4(f, fresh));
    cursor += std::popcount(fresh);
    previous = addresses[i + 3] >> shift;
    count += 4;
    flush_when_full();
  }
#endif
  for (; i < n; ++i) {
    const uint64_t address = addresses[i];
    const uint64_t first = address >> shift;
    if (first == (address + (size - 1)) >> shift) [[likely]]  // as above, a wrapping read is not one line
      keep(first);
    else
      each_line(address);
  }
  cursor_ = cursor;
  batched_entries_ += uint64_t(cursor - kept_from);
  batched_accesses_ += count;
}

namespace {

// Removes from lines[0, n) each line equal to the one before it (`previous` before the first), in place;
// returns how many remain. Four at a time with AVX2: each lane compared with its predecessor, the new
// ones packed by a permute (lanes.hpp); the predecessors come from the register, since the packed stores
// may overwrite the line before the next four.
size_t drop_repeats(uint64_t* lines, size_t n, uint64_t previous) {
  size_t out = 0, i = 0;
#if defined(__AVX2__)
  __m256i before_first = _mm256_set1_epi64x(int64_t(previous));
  for (; i + 4 <= n; i += 4) {
    const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lines + i));
    const unsigned fresh = detail::new_lines4(v, before_first);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(lines + out), detail::pack4(v, fresh));
    out += size_t(std::popcount(fresh));
    before_first = _mm256_permute4x64_epi64(v, 0xff);
  }
  if (i > 0) previous = uint64_t(_mm256_extract_epi64(before_first, 0));
#endif
  for (; i < n; ++i) {
    const uint64_t line = lines[i];
    lines[out] = line;
    out += line != previous ? 1 : 0;
    previous = line;
  }
  return out;
}

}  // namespace

void LruSweep::flush() {
  uint64_t* const lines = pending_.data() + 1;
  const size_t all = size_t(cursor_ - lines);
  cursor_ = lines;
  if (all == 0) return;
  // Lines from access() come with their repeats (then the batch is searched for them, the lines from
  // reads() among them, which have none, left as they are); those from reads() without, and counted.
  accesses_ += all - batched_entries_ + batched_accesses_;
  const uint64_t last = lines[all - 1];
  size_t n = all == batched_entries_ ? all : drop_repeats(lines, all, pending_[0]);
  batched_entries_ = batched_accesses_ = 0;
  pending_[0] = last;
  gathered_ += n;
  uint64_t dropped = 0;  // lines at distance 0 in a coarser set count that divides this one
  for (size_t i = 0; i < groups_.size(); ++i) {
    Group& g = groups_[i];
    g.histogram[0] += dropped;
    if (i + 1 < groups_.size() && g.pairs_with(groups_[i + 1])) {
      // Two set counts in one loop: their stacks are independent, so the updates of one overlap the
      // other's, where one set count alone waits on its own stores whenever a set comes back soon.
      Group& next = groups_[i + 1];
      uint64_t dropped_here = 0;
      const size_t left = g.run_with(next, lines, n, next.refined_by_rest, &dropped_here);
      dropped += dropped_here;
      next.histogram[0] += dropped;
      dropped += n - dropped_here - left;
      n = left;
      ++i;
      continue;
    }
    const size_t left = g.run(lines, n, g.refined_by_rest);
    dropped += n - left;
    n = left;
  }
}

uint64_t LruSweep::stack_visits() {
  flush();
  uint64_t v = 0;
  for (const Group& g : groups_) v += g.visits;
  return v;
}

void LruSweep::reset_counts() {
  flush();
  for (Group& g : groups_) std::fill(g.histogram.begin(), g.histogram.end(), 0);
  accesses_ = gathered_ = 0;
}

std::vector<SweepResult> LruSweep::results() {
  flush();
  std::vector<SweepResult> out;
  for (uint64_t size : spec_.sizes)
    for (uint32_t ways : spec_.ways) {
      const uint64_t sets = size / (uint64_t{ways} * spec_.line);
      const Group& g =
          *std::find_if(groups_.begin(), groups_.end(), [&](const Group& x) { return x.sets == sets; });
      uint64_t hits = accesses_ - gathered_;  // repeats of the previous line
      for (uint32_t d = 0; d < ways; ++d) hits += g.histogram[d];
      out.push_back({size, ways, spec_.line, sets, accesses_, hits, accesses_ - hits});
    }
  return out;
}

}  // namespace raycurve::sim
