#include "raycurve/latency.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/statistics.hpp"
#include "raycurve/volume.hpp"

namespace raycurve {

namespace {

// The lines in the order the cycle visits them (Sattolo's shuffle: every permutation it makes is one
// cycle through all the lines).
std::vector<uint32_t> cycle_order(uint64_t lines, uint64_t seed) {
  if (lines == 0 || lines > (uint64_t{1} << 32))
    throw UsageError("a pointer chase needs 1 to 2^32 lines, not " + std::to_string(lines));
  std::vector<uint32_t> order(lines);
  for (uint64_t i = 0; i < lines; ++i) order[i] = uint32_t(i);
  SplitMix64 rng(seed);
  for (uint64_t i = lines - 1; i > 0; --i) std::swap(order[i], order[rng.below(i)]);
  return order;
}

}  // namespace

std::vector<uint32_t> chase_cycle(uint64_t lines, uint64_t seed) {
  const std::vector<uint32_t> order = cycle_order(lines, seed);
  std::vector<uint32_t> next(lines);
  for (uint64_t k = 0; k < lines; ++k) next[order[k]] = order[(k + 1) % lines];
  return next;
}

[[gnu::noinline]] void* follow_pointers(void* start, uint64_t steps) {
  void* p = start;
  for (uint64_t i = 0; i < steps; ++i) p = *static_cast<void**>(p);
  return p;
}

namespace {

template <int K>
[[gnu::noinline]] void follow_chains(void** chains, uint64_t steps) {
  void* p[K];
  std::copy(chains, chains + K, p);
  for (uint64_t i = 0; i < steps; ++i)
    for (int c = 0; c < K; ++c) p[c] = *static_cast<void**>(p[c]);
  std::copy(p, p + K, chains);
}

}  // namespace

void follow_pointers_overlapped(void** chains, int k, uint64_t steps) {
  static_assert(kMaxChains == 64);
  switch (k) {
    case 2:
      return follow_chains<2>(chains, steps);
    case 4:
      return follow_chains<4>(chains, steps);
    case 8:
      return follow_chains<8>(chains, steps);
    case 16:
      return follow_chains<16>(chains, steps);
    case 32:
      return follow_chains<32>(chains, steps);
    case 64:
      return follow_chains<64>(chains, steps);
    default:
      throw UsageError("an overlapped chase takes 2, 4, ... 64 chains, not " + std::to_string(k));
  }
}

namespace {

// A ring of pointers over `bytes` rounded down to whole lines of o.line, one at the start of each line
// in the cycle's order. Allocated as volumes are (64-byte aligned, 2 MB pages advised from 2 MB up), so
// that a chase past the caches meets the TLB as the renderer's misses do.
struct Ring {
  std::vector<uint32_t> order;  // the lines in the order the cycle visits them
  VoxelBuffer<uint8_t> buffer;
  char* base = nullptr;
  uint64_t lines = 0, bytes = 0;

  Ring(uint64_t size, const ChaseOptions& o) {
    if (o.line < sizeof(void*) || !std::has_single_bit(o.line))
      throw UsageError("a pointer chase needs a line size that is a power of two from 8, not " +
                       std::to_string(o.line));
    lines = size / o.line;
    if (lines < 2)
      throw UsageError("a pointer chase over " + std::to_string(size) +
                       " bytes has fewer than two lines of " + std::to_string(o.line));
    order = cycle_order(lines, o.seed);
    bytes = lines * o.line;
    buffer = VoxelBuffer<uint8_t>(bytes);
    base = reinterpret_cast<char*>(buffer.data());
    for (uint64_t k = 0; k < lines; ++k)
      *reinterpret_cast<void**>(base + uint64_t(order[k]) * o.line) =
          base + uint64_t(order[(k + 1) % lines]) * o.line;
  }
  // Where a chase stopped must be a line of the ring: checking it keeps the passes from being dropped as
  // unused.
  void check(const void* p) const {
    const char* c = static_cast<const char*>(p);
    if (c < base || c >= base + bytes) throw InputError("a pointer chase left its ring");
  }
};

// ns per load of `loads` loads taken by pass().
template <class Pass>
double timed(Pass&& pass, uint64_t loads) {
  const auto t0 = std::chrono::steady_clock::now();
  pass();
  return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() /
         double(loads);
}

}  // namespace

ChaseResult chase_latency(uint64_t bytes, const ChaseOptions& o) {
  Ring ring(bytes, o);
  const uint64_t lines = ring.lines, size = ring.bytes;
  const std::vector<uint32_t>& order = ring.order;
  char* base = ring.base;
  ChaseResult r;
  r.bytes = size;
  // Every line at least twice where that is cheap; a ring far past the caches needs no full lap.
  r.loads = std::max(o.min_loads, std::min(2 * lines, 4 * o.min_loads));
  void* p = follow_pointers(base, r.loads);  // untimed: brings the ring in and settles the TLB
  std::vector<double> ns;
  for (int k = 0; k < std::max(1, o.repetitions); ++k)
    ns.push_back(timed([&] { p = follow_pointers(p, r.loads); }, r.loads));
  ring.check(p);
  r.ns_per_load = median(ns);
  r.ns_min = *std::min_element(ns.begin(), ns.end());
  r.ns_max = *std::max_element(ns.begin(), ns.end());
  // The overlapped readings: k chains starting spread evenly along the cycle, so that each has lines / k
  // lines of its own before it reaches where the next began; as many loads in all as one dependent pass.
  for (int k = 2; k <= kMaxChains && uint64_t(k) * 4 <= lines; k *= 2) {
    void* chains[kMaxChains];
    for (int c = 0; c < k; ++c)
      chains[c] = base + uint64_t(order[uint64_t(c) * lines / uint64_t(k)]) * o.line;
    const uint64_t steps = std::max<uint64_t>(1, r.loads / uint64_t(k));
    std::vector<double> passes;
    for (int rep = 0; rep < 3; ++rep)
      passes.push_back(timed([&] { follow_pointers_overlapped(chains, k, steps); }, steps * uint64_t(k)));
    for (int c = 0; c < k; ++c) ring.check(chains[c]);
    const double ns_k = median(passes);
    const double before = r.overlap.empty() ? r.ns_per_load : r.overlap.back().second;
    r.overlap.emplace_back(k, ns_k);
    if (r.overlapped_chains == 0 || ns_k < r.overlapped_ns_per_load)
      r.overlapped_ns_per_load = ns_k, r.overlapped_chains = k;
    if (ns_k > 0.9 * before) break;  // doubling the chains gained under a tenth: the floor
  }
  r.huge_page_bytes = ring.buffer.huge_page_bytes();
  return r;
}

namespace {

// `steps` dependent steps on v, each two ALU operations the compiler cannot see through, leaving v as
// it was: a pause that the next load's address waits on.
[[gnu::always_inline]] inline uint64_t pause_on(uint64_t v, uint64_t steps) {
  for (uint64_t j = 0; j < steps; ++j) {
    asm volatile("" : "+r"(v));
    v ^= 1;
    asm volatile("" : "+r"(v));
    v ^= 1;
  }
  return v;
}

}  // namespace

[[gnu::noinline]] void* follow_pointers_paused(void* start, uint64_t loads, uint64_t steps) {
  uint64_t p = reinterpret_cast<uint64_t>(start);
  for (uint64_t i = 0; i < loads; ++i) p = pause_on(*reinterpret_cast<const uint64_t*>(p), steps);
  return reinterpret_cast<void*>(p);
}

[[gnu::noinline]] uint64_t pause_only(uint64_t v, uint64_t loads, uint64_t steps) {
  for (uint64_t i = 0; i < loads; ++i) v = pause_on(v, steps);
  return v;
}

void check_pauses(const std::vector<double>& pauses_ns, const std::string& what) {
  if (pauses_ns.size() < 2 || pauses_ns.front() != 0)
    throw UsageError(what + "a pause test needs at least two pauses, the first of 0 ns");
  for (size_t i = 1; i < pauses_ns.size(); ++i)
    if (!(pauses_ns[i] > pauses_ns[i - 1]) || !(pauses_ns[i] <= 10000)) {
      char text[96];
      std::snprintf(text, sizeof text, "%g ns after %g", pauses_ns[i], pauses_ns[i - 1]);
      throw UsageError(what + "a pause test's pauses must ascend and stay within 10 us, not " + text);
    }
}

PauseTest pause_test(uint64_t bytes, const std::vector<double>& pauses_ns, const ChaseOptions& o) {
  static_assert(sizeof(void*) == sizeof(uint64_t));
  check_pauses(pauses_ns);
  const Ring ring(bytes, o);
  const uint64_t lines = ring.lines;
  PauseTest t;
  t.bytes = ring.bytes;
  t.lines = lines;
  // Two laps where that is cheap; past a million loads a pass is long enough to time, and a ring that
  // large lives past the caches whatever the pause.
  t.loads = std::clamp<uint64_t>(2 * lines, 1 << 16, 1 << 20);
  // The pause's speed: ns per step, from pauses of 64 steps timed alone (the fastest of 3 passes; each
  // reading then times its own pause).
  uint64_t sink = 0;
  double step_ns = 0;
  for (int rep = 0; rep < 3; ++rep) {
    const double ns = timed([&] { sink = pause_only(sink, 1 << 14, 64); }, (1 << 14) * 64);
    step_ns = rep == 0 ? ns : std::min(step_ns, ns);
  }
  if (!(step_ns > 0)) step_ns = 0.5;  // a clock too coarse to time it: about one cycle per operation
  void* p = ring.base;
  for (const double want : pauses_ns) {
    PausedReading r;
    r.requested_ns = want;
    r.steps = want > 0 ? std::max<uint64_t>(1, uint64_t(want / step_ns + 0.5)) : 0;
    // One untimed lap (or as much as a pass) with this pause first, so that the ring is as this pace
    // leaves it.
    p = follow_pointers_paused(p, std::min(lines, t.loads), r.steps);
    std::vector<double> chased, alone;
    for (int rep = 0; rep < 3; ++rep) {
      chased.push_back(timed([&] { p = follow_pointers_paused(p, t.loads, r.steps); }, t.loads));
      alone.push_back(r.steps == 0 ? 0.0
                                   : timed([&] { sink = pause_only(sink, t.loads, r.steps); }, t.loads));
    }
    // The fastest pass of each: time the process spent descheduled only adds (the lines other tenants
    // evict meanwhile are lost in every pass alike).
    r.pause_ns = *std::min_element(alone.begin(), alone.end());
    r.ns_per_load = *std::min_element(chased.begin(), chased.end()) - r.pause_ns;
    r.lap_ms = double(lines) * (r.ns_per_load + r.pause_ns) * 1e-6;
    t.readings.push_back(r);
  }
  ring.check(p);
  if (sink != 0) throw InputError("a pause changed what it paused on");
  judge(t);
  return t;
}

void judge(PauseTest& t) {
  t.ratio = 0, t.lost_in_time = false;
  if (t.readings.size() < 2) {
    t.verdict = "not judged: fewer than two readings";
    return;
  }
  const PausedReading &first = t.readings.front(), &last = t.readings.back();
  char text[512];
  if (!(first.ns_per_load > 0) || !(last.ns_per_load > 0)) {
    std::snprintf(text, sizeof text,
                  "not judged: at %s a load took %.1f ns with no pause and %.1f ns after %.0f ns pauses, "
                  "and a time that is not positive means the pause's own time, taken off, was not steady",
                  sim::size_text(t.bytes).c_str(), first.ns_per_load, last.ns_per_load, last.pause_ns);
    t.verdict = text;
    return;
  }
  t.ratio = last.ns_per_load / first.ns_per_load;
  // A load's time with a pause is the difference of two timings, the pause's own uncertain by about a
  // few thousandths of it (1 ns in 400 here): a rise within a hundredth of the pause says nothing, however
  // large against a fast level's latency.
  const double rise = last.ns_per_load - first.ns_per_load, noise = 0.01 * last.pause_ns;
  t.lost_in_time = t.ratio > 1 + kMemoryChange && rise > noise;
  if (!t.lost_in_time && t.ratio > 1 + kMemoryChange) {
    std::snprintf(text, sizeof text,
                  "held: at %s a load took %.1f ns with no pause and %.1f ns after %.0f ns pauses "
                  "(%.2fx, but the %.1f ns it rose is within a hundredth of the pause, the error of "
                  "timing the pause alone)",
                  sim::size_text(t.bytes).c_str(), first.ns_per_load, last.ns_per_load, last.pause_ns,
                  t.ratio, rise);
    t.verdict = text;
    return;
  }
  std::snprintf(
      text, sizeof text,
      t.lost_in_time
          ? "lost_in_time: at %s a load took %.1f ns with no pause and %.1f ns after %.0f ns pauses "
            "(%.2fx; over %.2fx counts): this machine loses lines at a rate in time as well as by capacity "
            "(as a cache shared with other tenants does), so one chain's latency at this size depends on "
            "how fast it laps its ring, and a slow reading is no proof that the data lives farther away"
          : "held: at %s a load took %.1f ns with no pause and %.1f ns after %.0f ns pauses "
            "(%.2fx; over %.2fx counts): where the lines live depends on the size, not on how long a "
            "chain takes to come back to them",
      sim::size_text(t.bytes).c_str(), first.ns_per_load, last.ns_per_load, last.pause_ns, t.ratio,
      1 + kMemoryChange);
  t.verdict = text;
}

nlohmann::json to_json(const PauseTest& t) {
  nlohmann::json readings = nlohmann::json::array();
  for (const PausedReading& r : t.readings)
    readings.push_back({{"requested_ns", r.requested_ns},
                        {"steps", r.steps},
                        {"pause_ns", r.pause_ns},
                        {"ns_per_load", r.ns_per_load},
                        {"lap_ms", r.lap_ms}});
  return {{"bytes", t.bytes},     {"lines", t.lines}, {"loads", t.loads},
          {"readings", readings}, {"ratio", t.ratio}, {"lost_in_time", t.lost_in_time},
          {"verdict", t.verdict}};
}

std::vector<uint64_t> chase_sizes(const std::vector<sim::LevelSpec>& levels, uint64_t data_bytes) {
  if (levels.empty()) throw UsageError("no cache level to chase");
  std::vector<uint64_t> sizes;
  sizes.push_back(levels[0].size / 2);
  for (size_t i = 1; i < levels.size(); ++i) {
    const uint64_t mean = uint64_t(std::sqrt(double(levels[i - 1].size) * double(levels[i].size)));
    sizes.push_back(mean >= 8192 ? mean / 4096 * 4096 : mean);  // whole pages where that is possible
  }
  const uint64_t last = levels.back().size;
  sizes.push_back(std::max(4 * last, std::min(data_bytes, kMaxBeyondBytes)));
  return sizes;
}

void flag_level_costs(std::vector<LevelMissCost>& levels, const ChaseResult& beyond,
                      const std::string& when) {
  for (size_t i = 0; i < levels.size(); ++i) {
    LevelMissCost& l = levels[i];
    l.flags.clear();
    if (!(l.ns_per_miss > 0))
      l.flags.push_back("not_positive: the chase past " + l.level + " was no slower than the one it holds");
    const double own = l.resident.ns_per_load, past = beyond.ns_per_load;
    if (past > 0 && own >= kNotHeldFraction * past) {
      const std::string priced = i == 0 ? "so " + l.level + "'s miss is priced near nothing"
                                        : "so " + levels[i - 1].level +
                                              "'s miss is priced near a memory access and " + l.level +
                                              "'s near nothing";
      char text[512];
      std::snprintf(text, sizeof text,
                    "not_held: the %s chase that %s should hold took %.1f ns a load, %.0f%% of the %.1f ns "
                    "past the last level (%.0f%% or more counts): %s did not hold it %s (a cache shared "
                    "with other tenants, or smaller than reported), %s",
                    sim::size_text(l.resident.bytes).c_str(), l.level.c_str(), own, 100 * own / past, past,
                    100 * kNotHeldFraction, l.level.c_str(), when.c_str(), priced.c_str());
      l.flags.push_back(text);
    }
  }
}

bool MissCosts::usable() const {
  if (levels.empty() || !reason.empty()) return false;
  for (const LevelMissCost& l : levels)
    if (!(l.ns_per_miss > 0)) return false;
  return true;
}

bool chase_allowed(uint64_t bytes) {
  const uint64_t memory = sim::physical_memory_bytes();
  return bytes <= kMaxChaseBytes && (memory == 0 || bytes <= memory / 4);
}

ChaseOptions chase_options_for(const std::vector<sim::LevelSpec>& levels, ChaseOptions o) {
  if (!levels.empty()) o.line = std::max<uint32_t>(levels[0].line, sizeof(void*));
  return o;
}

MissCosts skipped_miss_costs(const std::vector<sim::LevelSpec>& levels) {
  MissCosts m;
  m.line = chase_options_for(levels).line;
  m.reason = "skipped by --no-chases";
  return m;
}

MissCosts measure_miss_costs(const std::vector<sim::LevelSpec>& levels, uint64_t data_bytes, ChaseOptions o) {
  return measure_miss_costs(levels, std::vector<uint64_t>{data_bytes}, o);
}

MissCosts measure_miss_costs(const std::vector<sim::LevelSpec>& levels,
                             const std::vector<uint64_t>& data_sizes, ChaseOptions o) {
  std::vector<uint64_t> data = data_sizes;
  std::sort(data.begin(), data.end());
  data.erase(std::unique(data.begin(), data.end()), data.end());
  const uint64_t data_bytes = data.empty() ? 0 : data.back();
  MissCosts m;
  if (levels.empty()) {
    m.reason = "no simulated cache level";
    return m;
  }
  o = chase_options_for(levels, o);
  m.line = o.line;
  const std::vector<uint64_t> sizes = chase_sizes(levels, data_bytes);
  const uint64_t largest = *std::max_element(sizes.begin(), sizes.end());
  if (largest > kMaxChaseBytes) {
    m.reason = "a chase past " + levels.back().name + " (" + sim::size_text(levels.back().size) +
               ") would take " + sim::size_text(largest) + ", more than the " +
               sim::size_text(kMaxChaseBytes) + " a chase may take";
    return m;
  }
  if (!chase_allowed(largest)) {
    m.reason = "a chase through these levels would take " + sim::size_text(largest) +
               ", more than a quarter of this machine's memory";
    return m;
  }
  std::vector<ChaseResult> chases;
  for (uint64_t s : sizes) chases.push_back(chase_latency(s, o));
  for (size_t i = 0; i < levels.size(); ++i) {
    m.levels.push_back({levels[i].name,
                        chases[i],
                        chases[i + 1].ns_per_load - chases[i].ns_per_load,
                        chases[i + 1].overlapped_ns_per_load - chases[i].overlapped_ns_per_load,
                        {}});
  }
  m.beyond = chases.back();
  flag_level_costs(m.levels, m.beyond);
  const ChaseResult& last = chases[levels.size() - 1];
  for (uint64_t d : data) {
    const uint64_t size = chase_sizes(levels, d).back();
    const ChaseResult past = size == m.beyond.bytes ? m.beyond : chase_latency(size, o);
    m.by_data.push_back({d,
                         past,
                         past.ns_per_load - last.ns_per_load,
                         past.overlapped_ns_per_load - last.overlapped_ns_per_load,
                         {}});
  }
  return m;
}

void take_pause_tests(MissCosts& m, const std::vector<double>& pauses_ns, ChaseOptions o) {
  o.line = m.line;
  std::map<uint64_t, PauseTest> taken;  // by chase size
  for (DataMissCost& d : m.by_data) {
    auto it = taken.find(d.past.bytes);
    if (it == taken.end()) it = taken.emplace(d.past.bytes, pause_test(d.past.bytes, pauses_ns, o)).first;
    d.paused = it->second;
  }
}

nlohmann::json to_json(const ChaseResult& c) {
  nlohmann::json overlapped;  // null: not taken
  if (c.overlapped_chains > 0) {
    nlohmann::json by = nlohmann::json::array();
    for (const auto& [k, ns] : c.overlap) by.push_back({{"chains", k}, {"ns_per_load", ns}});
    overlapped = {
        {"ns_per_load", c.overlapped_ns_per_load}, {"chains", c.overlapped_chains}, {"by_chains", by}};
  }
  return {{"bytes", c.bytes},
          {"loads", c.loads},
          {"ns_per_load", c.ns_per_load},
          {"ns_min", c.ns_min},
          {"ns_max", c.ns_max},
          {"huge_page_bytes", c.huge_page_bytes >= 0 ? nlohmann::json(c.huge_page_bytes) : nlohmann::json()},
          {"overlapped", overlapped}};
}

nlohmann::json to_json(const MissCosts& m) {
  nlohmann::json levels = nlohmann::json::array();
  for (const LevelMissCost& l : m.levels)
    levels.push_back({{"level", l.level},
                      {"ns_per_miss", l.ns_per_miss},
                      {"overlapped_ns_per_miss", l.overlapped_ns_per_miss},
                      {"chase", to_json(l.resident)},
                      {"flags", l.flags}});
  nlohmann::json j = {
      {"method",
       "dependent pointer chases, one load per line in a random single cycle; a level's miss "
       "costs the next chase's latency less its own; overlapped: the same cycle chased as 2, 4, ... "
       "independent chains at once until doubling them gains under a tenth: the lowest time "
       "per load (the floor that overlapping misses reach), and a miss's cost from those"},
      {"line_bytes", m.line},
      {"levels", levels},
      {"usable", m.usable()}};
  j["beyond"] = m.levels.empty() ? nlohmann::json(nullptr) : to_json(m.beyond);
  nlohmann::json by_data = nlohmann::json::array();
  for (const DataMissCost& d : m.by_data) {
    by_data.push_back({{"data_bytes", d.data_bytes},
                       {"ns_per_miss", d.ns_per_miss},
                       {"overlapped_ns_per_miss", d.overlapped_ns_per_miss},
                       {"chase", to_json(d.past)}});
    if (!d.paused.readings.empty()) by_data.back()["paused"] = to_json(d.paused);
  }
  if (!m.levels.empty()) j["last_level_by_data"] = by_data;
  if (!m.reason.empty()) j["reason"] = m.reason;
  return j;
}

void mark_memory_drift(nlohmann::json& costs, const std::map<uint64_t, ChaseResult>& before) {
  costs["flags"] = nlohmann::json::array();
  if (!costs.contains("last_level_by_data")) return;
  const auto moved = [](double from, double to) {
    return from > 0 && to > 0 && std::abs(to / from - 1) > kMemoryChange;
  };
  for (nlohmann::json& d : costs["last_level_by_data"]) {
    const auto it = before.find(d["data_bytes"].get<uint64_t>());
    if (it == before.end()) continue;
    const ChaseResult& b = it->second;
    d["before"] = to_json(b);
    const double after = d["chase"]["ns_per_load"].get<double>();
    // Read without operator[], which would add a null "overlapped" to a chase that has none.
    const nlohmann::json& chase = d["chase"];
    const auto floor = chase.find("overlapped");
    const double floor_after = floor != chase.end() && floor->is_object() && floor->contains("ns_per_load")
                                   ? (*floor)["ns_per_load"].get<double>()
                                   : 0.0;
    const bool chain = moved(b.ns_per_load, after), overlapped = moved(b.overlapped_ns_per_load, floor_after);
    if (!chain && !overlapped) continue;
    char text[384], change[32] = "";  // the chain's change, where both readings are latencies
    if (b.ns_per_load > 0 && after > 0)
      std::snprintf(change, sizeof change, " (%+.0f%%)", 100 * (after / b.ns_per_load - 1));
    int n =
        std::snprintf(text, sizeof text,
                      "memory_changed: past the last level at %s one chain took %.1f ns a load before that "
                      "volume's experiments and %.1f ns after the run's%s%s",
                      sim::size_text(b.bytes).c_str(), b.ns_per_load, after, change, chain ? "" : " (held)");
    if (b.overlapped_ns_per_load > 0 && floor_after > 0 && n > 0 && size_t(n) < sizeof text)
      n += std::snprintf(text + n, sizeof text - size_t(n),
                         "; the floor of independent chains %.2f and %.2f ns (%+.0f%%)%s",
                         b.overlapped_ns_per_load, floor_after,
                         100 * (floor_after / b.overlapped_ns_per_load - 1), overlapped ? "" : " (held)");
    if (n > 0 && size_t(n) < sizeof text)
      std::snprintf(text + n, sizeof text - size_t(n), "; a change of more than %.0f%% counts",
                    100 * kMemoryChange);
    costs["flags"].push_back(text);
  }
}

std::vector<std::pair<std::string, double>> miss_costs_ns(const nlohmann::json& j, const char* field) {
  std::vector<std::pair<std::string, double>> out;
  if (!j.is_object() || !j.contains("levels") || !j["levels"].is_array() || j["levels"].empty()) return {};
  for (const nlohmann::json& l : j["levels"]) {
    if (!l.is_object() || !l.contains("level") || !l["level"].is_string() || !l.contains(field) ||
        !l[field].is_number())
      return {};
    const double ns = l[field].get<double>();
    if (!(ns > 0) || !std::isfinite(ns)) return {};
    out.emplace_back(l["level"].get<std::string>(), ns);
  }
  return out;
}

std::map<uint64_t, double> last_level_costs_by_data(const nlohmann::json& j, const char* field) {
  std::map<uint64_t, double> out;
  if (!j.is_object() || !j.contains("last_level_by_data") || !j["last_level_by_data"].is_array()) return {};
  for (const nlohmann::json& d : j["last_level_by_data"]) {
    if (!d.is_object() || !d.contains("data_bytes") || !d["data_bytes"].is_number_unsigned() ||
        !d.contains(field) || !d[field].is_number())
      return {};
    const double ns = d[field].get<double>();
    if (!(ns > 0) || !std::isfinite(ns)) return {};
    out[d["data_bytes"].get<uint64_t>()] = ns;
  }
  return out;
}

}  // namespace raycurve
