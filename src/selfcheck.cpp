#include "raycurve/selfcheck.hpp"

#include <algorithm>
#include <cstdlib>
#include <memory>

#include "raycurve/latency.hpp"
#include "raycurve/random.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"

namespace raycurve {

namespace {

struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};

}  // namespace

std::vector<KnownAnswerKernel> known_answer_kernels(const sim::LevelSpec& l1) {
  if (l1.ways < 2)
    throw sim::SpecError("the self-check needs an L1 of at least 2 ways, not " + sim::to_string(l1));
  const uint64_t line = l1.line, lines = l1.size / line, ways = l1.ways, sets = lines / ways;
  std::vector<KnownAnswerKernel> out;

  KnownAnswerKernel stream{"stream", {"l1d_fills", "l1d_demand_misses"}, {}, 0, 2, 0.2};
  for (uint64_t i = 0; i < 4 * lines; ++i) stream.ring.push_back(i * line);
  stream.buffer_bytes = 4 * lines * line;
  out.push_back(stream);

  SplitMix64 rng(0x5e1f);
  auto one_set = [&](const char* name, uint64_t count, int rounds, double tolerance) {
    KnownAnswerKernel k{name, {"l1d_demand_misses", "l1d_fills"}, {}, count * sets * line, rounds, tolerance};
    for (uint64_t i = 0; i < count; ++i) k.ring.push_back(i * sets * line);
    for (uint64_t i = count - 1; i > 1; --i)  // shuffle all but the first slot
      std::swap(k.ring[i], k.ring[1 + rng.below(i)]);
    return k;
  };
  out.push_back(one_set("set_thrash", 2 * ways, 200, 0.2));
  out.push_back(one_set("set_fit", std::max<uint64_t>(1, ways / 2), 400, 0.05));
  return out;
}

uint64_t predicted_misses(const KnownAnswerKernel& k, const sim::LevelSpec& l1, uint64_t base) {
  sim::HierarchyOptions o;
  o.classify_misses = false;
  sim::Hierarchy h({l1}, o);
  for (uint64_t off : k.ring) h.read(base + off, 8);
  const uint64_t warm = h.stats(0).misses;
  for (int r = 0; r < k.rounds; ++r)
    for (uint64_t off : k.ring) h.read(base + off, 8);
  return h.stats(0).misses - warm;
}

bool within_tolerance(uint64_t measured, uint64_t predicted, uint64_t loads, double tolerance) {
  const double d = measured > predicted ? double(measured - predicted) : double(predicted - measured);
  return d <= tolerance * double(loads);
}

bool SelfCheck::passed() const {
  return ran && !cases.empty() &&
         std::all_of(cases.begin(), cases.end(), [](const SelfCheckCase& c) { return c.pass; });
}

SelfCheck run_self_check(const sim::LevelSpec& l1, const CounterSupport& support) {
  if (!support.reason.empty()) {
    SelfCheck c;
    c.l1 = sim::to_string(l1);
    c.reason = "not run: " + support.reason;
    return c;
  }
  const EventList events = hardware_events(support, {"l1d_fills", "l1d_demand_misses"});
  if (events.empty()) {
    SelfCheck c;
    c.l1 = sim::to_string(l1);
    c.reason = "not run: the " + support.family + " table has no L1 event libpfm can encode";
    return c;
  }
  return run_self_check(l1, events);
}

SelfCheck run_self_check(const std::vector<sim::LevelSpec>& levels, const CounterSupport& support) {
  if (levels.empty()) return SelfCheck{false, "not run: no L1 to model", "", {}};
  return run_self_check(levels.front(), support);
}

SelfCheck run_self_check(const sim::LevelSpec& l1, const EventList& events) {
  SelfCheck out;
  out.l1 = sim::to_string(l1);
  std::vector<KnownAnswerKernel> kernels;
  try {
    kernels = known_answer_kernels(l1);
  } catch (const sim::SpecError& e) {
    out.reason = std::string("not run: ") + e.what();
    return out;
  }
  out.ran = true;
  for (const KnownAnswerKernel& k : kernels) {
    SelfCheckCase c{k.name, "", "", k.loads(), 0, std::nullopt, "", false};
    const std::pair<std::string, std::string>* ev = nullptr;
    for (const std::string& key : k.keys)
      for (const auto& e : events)
        if (!ev && e.first == key) ev = &e;
    if (!ev) {
      c.reason = "no event for " + k.keys.front();
      out.cases.push_back(c);
      continue;
    }
    c.key = ev->first;
    // The ring lives in a page-aligned buffer, each slot pointing at the next.
    const size_t bytes = (k.buffer_bytes + 4095) / 4096 * 4096;
    std::unique_ptr<char, FreeDeleter> buf(static_cast<char*>(std::aligned_alloc(4096, bytes)));
    if (!buf) {
      c.reason = "could not allocate " + std::to_string(bytes) + " bytes";
      out.cases.push_back(c);
      continue;
    }
    for (size_t i = 0; i < k.ring.size(); ++i)
      *reinterpret_cast<void**>(buf.get() + k.ring[i]) = buf.get() + k.ring[(i + 1) % k.ring.size()];
    c.predicted = predicted_misses(k, l1, reinterpret_cast<uint64_t>(buf.get()));
    CounterGroup g(EventList{*ev});
    if (!g.ok()) {
      c.reason = g.reason();
      out.cases.push_back(c);
      continue;
    }
    const std::vector<CounterValue> empty = g.measure_empty();
    void* start = buf.get() + k.ring.front();
    void* p = follow_pointers(start, k.ring.size());  // warm-up pass
    g.start();
    p = follow_pointers(p, k.loads());
    g.stop();
    if (p != start) {  // whole rounds end where they began; also keeps the chase from being optimised out
      c.reason = "the chase did not return to its start";
      out.cases.push_back(c);
      continue;
    }
    const std::vector<CounterValue> v = subtract_empty(g.read(), empty);
    c.event = v.front().event;
    if (std::find(v.front().flags.begin(), v.front().flags.end(), "not_counted") != v.front().flags.end()) {
      c.reason = "the event was not counted";
    } else {
      c.measured = v.front().value;
      c.pass = within_tolerance(*c.measured, c.predicted, c.loads, k.tolerance);
    }
    out.cases.push_back(c);
  }
  return out;
}

nlohmann::json to_json(const SelfCheck& c) {
  nlohmann::json cases = nlohmann::json::array();
  for (const SelfCheckCase& k : c.cases)
    cases.push_back({{"name", k.name},
                     {"key", k.key},
                     {"event", k.event},
                     {"loads", k.loads},
                     {"predicted_misses", k.predicted},
                     {"measured", k.measured ? nlohmann::json(*k.measured) : nlohmann::json(nullptr)},
                     {"reason", k.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(k.reason)},
                     {"pass", k.pass}});
  return {{"ran", c.ran},
          {"passed", c.passed()},
          {"reason", c.reason.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.reason)},
          {"l1", c.l1},
          {"cases", cases}};
}

}  // namespace raycurve
