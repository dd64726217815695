// raycurve simulate: the cache simulator on an address trace file (din or raycurve's binary format).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "cli.hpp"
#include "raycurve/error.hpp"
#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/sim/partition.hpp"
#include "raycurve/sim/sweep.hpp"
#include "raycurve/sim/trace.hpp"
#include "raycurve/topology.hpp"

namespace raycurve::cli {

namespace {

using namespace raycurve::sim;

struct SimulateArgs {
  std::string trace, format, inclusion = "non-inclusive", sample, sweep, seed = "1", policy, skip, limit,
                             threads = "1";
  bool read_first = false;
  bool inclusion_given = false, seed_given = false;
  std::vector<std::string> caches;
  bool json = false, no_classify = false, classify = false;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Sends a block of the trace to a simulator; adds the seconds spent to `seconds`. Returns how many data
// accesses it sent.
uint64_t timed_replay(AccessSink& sink, std::span<const Access> block, double& seconds,
                      uint64_t* control = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  const uint64_t sent = replay(sink, block, control);
  seconds += seconds_since(t0);
  return sent;
}

nlohmann::json level_json(const LevelSpec& s, const LevelStats& st, bool classified) {
  nlohmann::json j = {{"name", s.name},
                      {"spec", to_string(s)},
                      {"size", s.size},
                      {"ways", s.ways},
                      {"line", s.line},
                      {"sets", s.sets()},
                      {"policy", policy_name(s.policy)},
                      {"accesses", st.accesses},
                      {"hits", st.hits},
                      {"misses", st.misses},
                      {"miss_ratio", st.accesses ? double(st.misses) / double(st.accesses) : 0.0},
                      {"evictions", st.evictions},
                      {"writebacks", st.writebacks},
                      {"invalidations", st.invalidations}};
  if (classified) {
    j["compulsory"] = st.compulsory;
    j["capacity"] = st.capacity;
    j["conflict"] = st.conflict;
  }
  return j;
}

uint32_t parse_fraction(const std::string& text) {
  if (text.rfind("1/", 0) != 0) throw UsageError("--sample-sets: '" + text + "' is not 1/N");
  const uint64_t n = parse_uint(text.substr(2), "--sample-sets", 1, 64);
  return uint32_t(n);
}

// `parse()`'s result; its SpecError becomes a UsageError naming `option`.
template <class F>
auto parsed(const char* option, F&& parse) {
  try {
    return parse();
  } catch (const SpecError& e) {
    throw UsageError(std::string(option) + ": " + e.what());
  }
}

// What the options ask for, checked before the trace is opened: bad usage exits 2 before a possibly
// large file is read, and bad content exits 1 after.
struct SimulatePlan {
  bool machine = false;  // no --cache and no --sweep: this machine's caches
  TraceFormat format = TraceFormat::din;
  bool detect = false;  // the format found from the trace's first line
  uint32_t threads_asked = 1, sample = 1;
  uint64_t skip = 0, limit = UINT64_MAX;
  bool limited = false;
  std::vector<LevelSpec> levels;
  HierarchyOptions options;
  SweepSpec sweep_spec;
  std::vector<std::string> notes;  // of this machine's hierarchy
};

// A sweep is a set of single LRU caches: what only a hierarchy has is refused, not ignored.
void refuse_hierarchy_options(const SimulateArgs& a) {
  const auto refuse = [](const char* option, const char* why) {
    throw UsageError(std::string(option) + " applies to hierarchies, not to --sweep (" + why + ")");
  };
  if (!a.policy.empty()) refuse("--policy", "a sweep is LRU");
  if (a.inclusion_given) refuse("--inclusion", "its caches are single levels");
  if (a.seed_given) refuse("--seed", "a sweep is LRU, with no random replacement");
  if (a.no_classify) refuse("--no-classify", "a sweep does not classify misses");
  if (a.classify) refuse("--classify", "a sweep does not classify misses");
  if (a.threads != "1") refuse("--threads", "a sweep runs on one thread");
}

SimulatePlan plan_simulation(const SimulateArgs& a) {
  if (!a.caches.empty() && !a.sweep.empty())
    throw UsageError(
        "give either a hierarchy (--cache NAME=SIZE:WAYS:LINE[:POLICY], one per level) or --sweep");
  if (!a.policy.empty() && !a.caches.empty())
    throw UsageError(
        "--policy applies to this machine's hierarchy (no --cache); a --cache spec names its own");
  if (!a.sweep.empty()) refuse_hierarchy_options(a);
  SimulatePlan p;
  p.machine = a.caches.empty() && a.sweep.empty();
  const std::optional<Policy> machine_policy = parse_policy(a.policy.empty() ? "lru" : a.policy);
  if (!machine_policy) throw UsageError("--policy: '" + a.policy + "' (expected lru, plru, fifo or random)");
  p.detect = a.format.empty();
  if (a.format == "bin")
    p.format = TraceFormat::bin;
  else if (a.format == "lackey")
    p.format = TraceFormat::lackey;
  else if (!p.detect && a.format != "din")
    throw UsageError("--trace-format: '" + a.format + "' (expected din, lackey or bin)");
  p.threads_asked = uint32_t(parse_uint(a.threads, "--threads", 1, 1024));
  p.skip = a.skip.empty() ? 0 : parse_uint(a.skip, "--skip", 0, UINT64_MAX);
  p.limited = !a.limit.empty();
  p.limit = p.limited ? parse_uint(a.limit, "--limit", 1, UINT64_MAX) : UINT64_MAX;
  for (const std::string& c : a.caches)
    p.levels.push_back(parsed("--cache", [&] { return parse_level_spec(c); }));
  p.options.inclusion = parsed("--inclusion", [&] { return parse_inclusion(a.inclusion); });
  if (!a.sweep.empty()) p.sweep_spec = parsed("--sweep", [&] { return parse_sweep(a.sweep); });
  if (a.classify && a.no_classify) throw UsageError("give --classify or --no-classify, not both");
  p.options.classify_misses = a.classify;
  p.options.seed = parse_uint(a.seed, "--seed", 0, UINT64_MAX);
  p.sample = a.sample.empty() ? 1 : parse_fraction(a.sample);
  if (!a.sample.empty() && !a.sweep.empty())
    throw UsageError("--sample-sets applies to hierarchies, not to --sweep (a sweep has no sampled form)");
  // Without --cache: the caches hwloc reports here, as raycurve run simulates them (implausible levels
  // left out, assumptions noted).
  if (p.machine) {
    const SimulatedHierarchy h = to_simulated(discover_topology(), *machine_policy);
    p.levels = h.levels;
    p.notes = h.notes;
    if (p.levels.empty())
      throw InputError("hwloc reports no cache here that can be simulated; give the hierarchy with --cache");
  }
  if (a.seed_given && !p.levels.empty() &&
      std::none_of(p.levels.begin(), p.levels.end(),
                   [](const LevelSpec& l) { return l.policy == Policy::random; }))
    throw UsageError("--seed applies to random replacement, which no level here uses");
  return p;
}

// The simulators the trace streams through a block at a time (memory stays bounded for any length):
// the sweep, or the full hierarchy (its sets partitioned over threads where --threads and the levels
// allow it), and the sampled one beside it.
struct Simulators {
  std::unique_ptr<LruSweep> sweep;
  std::unique_ptr<Hierarchy> full, sampled;
  std::unique_ptr<PartitionedHierarchy> parted;
  PartitionPlan plan;

  // The one of the sweep and the full hierarchy that runs; its replay counts the data accesses (a pass
  // of its own over the block took 8% of the time of simulating the render's trace).
  AccessSink& main() {
    return sweep    ? static_cast<AccessSink&>(*sweep)
           : parted ? static_cast<AccessSink&>(*parted)
                    : static_cast<AccessSink&>(*full);
  }
  LevelStats full_stats(size_t level) const { return parted ? parted->stats(level) : full->stats(level); }
  void reset_counts() {
    if (sweep) sweep->reset_counts();
    if (full) full->reset_counts();
    if (parted) parted->reset_counts();
    if (sampled) sampled->reset_counts();
  }
};

Simulators make_simulators(const SimulateArgs& a, const SimulatePlan& p) {
  Simulators s;
  if (!a.sweep.empty()) {
    s.sweep = parsed("--sweep", [&] {
      try {
        return std::make_unique<LruSweep>(p.sweep_spec);
      } catch (const SpecError& e) {  // the sizes and ways given do not make caches
        throw SpecError("sweep '" + a.sweep + "': " + e.what());
      }
    });
    return s;
  }
  // Reading a trace takes a CPU of its own, but with --read-first: the threads asked are held to the
  // CPUs this process may use besides.
  const uint32_t cpus = usable_cpus();
  const uint32_t room = a.read_first ? cpus : std::max<uint32_t>(1, cpus - 1);
  s.plan = plan_partitions(p.levels, p.options, std::min(p.threads_asked, room));
  if (p.threads_asked > room && s.plan.reason.empty())
    s.plan.reason = "this process may use " + std::to_string(cpus) + " CPUs" +
                    (a.read_first ? "" : ", one of them reading the trace (--read-first reads it all first)");
  if (s.plan.threads > 1)
    s.parted = std::make_unique<PartitionedHierarchy>(p.levels, p.options, s.plan.threads);
  else
    s.full = std::make_unique<Hierarchy>(p.levels, p.options);
  if (p.sample > 1) {
    HierarchyOptions so = p.options;
    so.sample_every = p.sample;
    s.sampled = std::make_unique<Hierarchy>(p.levels, so);
  }
  return s;
}

// What streaming the trace counted, and the time each part took.
struct Streamed {
  // Counted: the data accesses after the warm-up, up to the limit; warm: those of the warm-up.
  uint64_t data = 0, fetches = 0, control = 0, warm = 0, skipped_lines = 0;
  TraceFormat format = TraceFormat::din;
  double sweep_s = 0, full_s = 0, sampled_s = 0, read_s = 0, split_s = 0, elapsed_s = 0;
};

// The trace into the simulators. It is read and parsed on a thread of its own, blocks ahead of the
// simulation; or, with --read-first, all of it before the simulation starts. Partitioned over threads,
// each block is also regrouped by partition there (the whole trace at once with --read-first), so that
// the simulating threads only simulate; but not where the trace's order counts beyond each partition (a
// warm-up or limit cut at a place in it, a sampled run beside), where the threads split each block
// themselves.
void stream(const SimulateArgs& a, const SimulatePlan& p, Simulators& s, Streamed& c, Progress& progress) {
  // Progress in MiB of the file (compressed, where it is), where its size is known: not for a pipe.
  std::error_code size_error;
  const uintmax_t file_bytes = a.trace == "-" ? 0 : std::filesystem::file_size(a.trace, size_error);
  uint64_t shown_mib = 0;
  double& main_s = s.sweep ? c.sweep_s : c.full_s;
  const auto send = [&](std::span<const Access> part) {
    uint64_t control = 0;
    const uint64_t sent = timed_replay(s.main(), part, main_s, &control);
    if (s.sampled) timed_replay(*s.sampled, part, c.sampled_s);
    c.control += control;
    c.fetches += part.size() - sent - control;
    return sent;
  };
  const bool arranged = s.parted && p.skip == 0 && !p.limited && !s.sampled;
  ReadAhead::Arrange arrange;
  if (arranged && !a.read_first)
    arrange = [&s](std::vector<Access>& block, std::vector<uint64_t>& info) {
      s.parted->arrange(block, info);
    };
  ReadAhead reader(a.trace, p.format, p.detect,
                   a.read_first ? ReadAhead::Threading::never : ReadAhead::Threading::automatic, arrange);
  c.format = reader.format();
  std::vector<Access> whole;
  if (a.read_first) {
    for (;;) {
      const std::vector<Access>& block = reader.next();
      if (block.empty()) break;
      whole.insert(whole.end(), block.begin(), block.end());
    }
  }
  const auto show_progress = [&] {
    if (!a.read_first && file_bytes > 0 && !size_error && reader.file_offset() >> 24 != shown_mib >> 4) {
      shown_mib = reader.file_offset() >> 20;
      progress.update(size_t(shown_mib), size_t(file_bytes >> 20));
    }
  };
  if (arranged && a.read_first) {  // the whole trace as one arranged block
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<uint64_t> info;
    s.parted->arrange(whole, info);
    c.split_s = seconds_since(t0);
    const auto t1 = std::chrono::steady_clock::now();
    c.data = s.parted->records_arranged(whole, info, &c.control, &c.fetches);
    c.full_s += seconds_since(t1);
    whole.clear();
  }
  while (arranged && !a.read_first) {
    const std::vector<Access>& block = reader.next();
    if (block.empty()) break;
    show_progress();
    const auto t0 = std::chrono::steady_clock::now();
    c.data += s.parted->records_arranged(block, reader.info(), &c.control, &c.fetches);
    c.full_s += seconds_since(t0);
  }
  size_t whole_at = 0;
  const auto next_block = [&]() -> std::span<const Access> {
    if (arranged) return {};
    if (!a.read_first) return reader.next();
    const size_t n = std::min(whole.size() - whole_at, TraceReader::kMaxAccesses);
    whole_at += n;
    return std::span<const Access>(whole.data() + whole_at - n, n);
  };
  for (bool done = false; !done;) {
    const std::span<const Access> block = next_block();
    if (block.empty()) break;
    show_progress();
    std::span<const Access> rest(block);
    if (c.warm < p.skip) {  // the warm-up: simulated, then its counts zeroed
      const size_t cut = after_data_accesses(rest, p.skip - c.warm);
      c.warm += send(rest.first(cut));
      rest = rest.subspan(cut);
      if (c.warm < p.skip) continue;
      s.reset_counts();
      c.fetches = c.control = 0;
    }
    if (p.limited) rest = rest.first(after_data_accesses(rest, p.limit - c.data));
    c.data += send(rest);
    done = p.limited && c.data == p.limit;
  }
  c.read_s = reader.busy_seconds();
  c.skipped_lines = reader.skipped_lines();
}

// The trace streamed (stream()), its errors as bad input naming the trace, and a warm-up or limit that
// the trace is too short for refused.
Streamed stream_trace(const SimulateArgs& a, const SimulatePlan& p, Simulators& s) {
  Progress progress("simulate, MiB of the trace");
  const auto start = std::chrono::steady_clock::now();
  const std::string name = a.trace == "-" ? std::string("standard input") : a.trace;
  Streamed c;
  try {
    stream(a, p, s, c, progress);
  } catch (const TraceError& e) {
    progress.finish();
    throw InputError(e.what());
  } catch (const SpecError& e) {  // a record the simulator has no form of
    progress.finish();
    throw InputError(name + ": " + e.what() + " (--sweep is a one-pass LRU stack; give --cache levels)");
  }
  if (p.skip > 0 && c.data == 0)
    throw InputError(name + ": --skip " + std::to_string(p.skip) +
                     " leaves nothing to count: the trace holds " + std::to_string(c.warm) +
                     " data accesses");
  if (p.limited && c.data < p.limit)
    throw InputError(name + ": --limit " + std::to_string(p.limit) + " reaches past the trace, which holds " +
                     std::to_string(c.warm + c.data) + " data accesses" +
                     (p.skip ? " (" + std::to_string(p.skip) + " of them the warm-up)" : ""));
  progress.finish();
  c.elapsed_s = seconds_since(start);
  return c;
}

// What was read, counted and skipped, and the time it took, as the JSON output opens.
nlohmann::json trace_json(const SimulateArgs& a, const SimulatePlan& p, const Streamed& c) {
  nlohmann::json out = {{"trace", a.trace},
                        {"format", format_name(c.format)},
                        {"trace_accesses", c.data},
                        {"instruction_fetches_skipped", c.fetches},
                        {"copy_back_and_invalidate_records", c.control},
                        {"warm_up_accesses", c.warm}};
  if (p.limited) out["limit"] = p.limit;
  if (c.format == TraceFormat::lackey) out["valgrind_lines_skipped"] = c.skipped_lines;
  out["read_seconds"] = c.read_s;
  if (c.split_s > 0) out["split_seconds"] = c.split_s;
  out["elapsed_seconds"] = c.elapsed_s;
  return out;
}

// The first words of the table's heading: what was counted, and what was not.
std::string counted_text(const Streamed& c, uint64_t skip) {
  std::string counted = std::to_string(c.data) + " data accesses (" + format_name(c.format) + "; " +
                        std::to_string(c.fetches) + " instruction fetches skipped";
  if (c.format == TraceFormat::lackey)
    counted += ", " + std::to_string(c.skipped_lines) + " of valgrind's own lines skipped";
  if (c.control) counted += ", " + std::to_string(c.control) + " copy-back and invalidate records applied";
  if (skip) counted += ", after " + std::to_string(c.warm) + " of warm-up";
  counted += ")";
  return counted;
}

// The sweep's results, as JSON or a table.
void report_sweep(const SimulateArgs& a, const SimulatePlan& p, Simulators& s, const Streamed& c) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<SweepResult> results = s.sweep->results();  // runs the last gathered lines
  const double seconds = c.sweep_s + seconds_since(t0);
  nlohmann::json rows = nlohmann::json::array();
  for (const SweepResult& r : results)
    rows.push_back({{"size", r.size},
                    {"ways", r.ways},
                    {"line", r.line},
                    {"sets", r.sets},
                    {"policy", "lru"},
                    {"accesses", r.accesses},
                    {"hits", r.hits},
                    {"misses", r.misses},
                    {"miss_ratio", r.accesses ? double(r.misses) / double(r.accesses) : 0.0}});
  nlohmann::json out = trace_json(a, p, c);
  out["sweep"] = a.sweep;
  out["results"] = rows;
  out["simulate_seconds"] = seconds;
  if (a.json) {
    std::printf("%s\n", out.dump(2).c_str());
    return;
  }
  std::printf("%s, read in %.3f s%s, LRU sweep in one pass: %.3f s, %.3f s in all\n\n",
              counted_text(c, p.skip).c_str(), c.read_s, a.read_first ? " first" : " alongside", seconds,
              c.elapsed_s);
  std::printf("%12s %6s %6s %8s %14s %14s %10s\n", "size", "ways", "line", "sets", "accesses", "misses",
              "miss ratio");
  for (const auto& r : rows)
    std::printf("%12llu %6u %6u %8llu %14llu %14llu %10.5f\n",
                static_cast<unsigned long long>(r["size"].get<uint64_t>()), r["ways"].get<uint32_t>(),
                r["line"].get<uint32_t>(), static_cast<unsigned long long>(r["sets"].get<uint64_t>()),
                static_cast<unsigned long long>(r["accesses"].get<uint64_t>()),
                static_cast<unsigned long long>(r["misses"].get<uint64_t>()), r["miss_ratio"].get<double>());
}

// The hierarchy's counts per level (the sampled run's where sets were sampled, with its error against
// the full run), as the JSON output holds them.
nlohmann::json hierarchy_json(const SimulateArgs& a, const SimulatePlan& p, const Simulators& s,
                              const Streamed& c) {
  nlohmann::json out = trace_json(a, p, c);
  const bool sampled = p.sample > 1;
  const double shown_s = sampled ? c.sampled_s : c.full_s;
  nlohmann::json lv = nlohmann::json::array();
  for (size_t i = 0; i < p.levels.size(); ++i)
    lv.push_back(
        level_json(p.levels[i], sampled ? s.sampled->stats(i) : s.full_stats(i), p.options.classify_misses));
  out["inclusion"] = inclusion_name(p.options.inclusion);
  out["hierarchy"] = p.machine ? "this machine (hwloc)" : "--cache";
  if (p.machine) out["hierarchy_notes"] = p.notes;
  out["levels"] = lv;
  out["simulate_seconds"] = shown_s;
  out["threads"] = {{"asked", p.threads_asked}, {"used", s.plan.threads}};
  if (!s.plan.reason.empty()) out["threads"]["why_fewer"] = s.plan.reason;
  if (sampled) {
    nlohmann::json err = nlohmann::json::array();
    for (size_t i = 0; i < p.levels.size(); ++i) {
      const LevelStats e = s.sampled->stats(i), f = s.full_stats(i);
      err.push_back(
          {{"name", p.levels[i].name},
           {"misses_estimate", e.misses},
           {"misses_full", f.misses},
           {"relative_error", f.misses ? (double(e.misses) - double(f.misses)) / double(f.misses) : 0.0}});
    }
    out["sampling"] = {{"fraction", "1/" + std::to_string(p.sample)},
                       {"simulate_seconds_full", c.full_s},
                       {"speedup", shown_s > 0 ? c.full_s / shown_s : 0.0},
                       {"levels", err}};
  }
  return out;
}

// hierarchy_json's counts as the table `simulate` prints.
void print_hierarchy(const SimulateArgs& a, const SimulatePlan& p, const Simulators& s, const Streamed& c,
                     const nlohmann::json& out) {
  const double shown_s = out["simulate_seconds"].get<double>();
  std::printf("%s, read in %.3f s%s, %s, simulated in %.3f s%s, %.3f s in all\n\n",
              counted_text(c, p.skip).c_str(), c.read_s,
              a.read_first ? (c.split_s > 0 ? " first (and split by partition in " +
                                                  std::to_string(c.split_s).substr(0, 5) + " s)"
                                            : std::string(" first"))
                                 .c_str()
                           : " alongside",
              inclusion_name(p.options.inclusion), shown_s,
              p.sample > 1 ? (" (1/" + std::to_string(p.sample) +
                              " of the sets; counts scaled, the top level's accesses in full)")
                                 .c_str()
                           : "",
              c.elapsed_s);
  if (p.threads_asked > 1)
    std::printf("threads: %u of %u asked, each simulating a partition of the sets%s%s\n\n", s.plan.threads,
                p.threads_asked, s.plan.reason.empty() ? "" : "; fewer: ", s.plan.reason.c_str());
  if (p.machine) {
    std::printf("hierarchy: this machine's caches as hwloc reports them (--cache gives others)\n");
    for (const std::string& n : p.notes) std::printf("  %s\n", n.c_str());
    std::printf("\n");
  }
  const bool classified = p.options.classify_misses;
  std::printf("%-8s %-22s %14s %14s %10s %12s %12s", "level", "spec", "accesses", "misses", "miss ratio",
              "evictions", "writebacks");
  if (classified) std::printf(" %12s %12s %12s", "compulsory", "capacity", "conflict");
  std::printf("\n");
  const auto count = [](const nlohmann::json& l, const char* k) {
    return static_cast<unsigned long long>(l[k].get<uint64_t>());
  };
  for (const auto& l : out["levels"]) {
    std::printf("%-8s %-22s %14llu %14llu %10.5f %12llu %12llu", l["name"].get<std::string>().c_str(),
                l["spec"].get<std::string>().c_str(), count(l, "accesses"), count(l, "misses"),
                l["miss_ratio"].get<double>(), count(l, "evictions"), count(l, "writebacks"));
    if (classified)
      std::printf(" %12llu %12llu %12llu", count(l, "compulsory"), count(l, "capacity"),
                  count(l, "conflict"));
    std::printf("\n");
  }
  if (p.sample > 1) {
    const nlohmann::json& sampling = out["sampling"];
    if (c.full_s >= 0.01) {
      const double speedup = sampling["speedup"].get<double>();
      std::printf(
          "\nsampling 1/%u: %.1fx %s than the full run (%.3f s); error of the miss estimate:", p.sample,
          speedup >= 1 ? speedup : 1 / speedup, speedup >= 1 ? "faster" : "slower", c.full_s);
    } else  // a speed-up of microseconds is noise
      std::printf(
          "\nsampling 1/%u: the full run took %.4f s, too short to time a speed-up; error of the miss "
          "estimate:",
          p.sample, c.full_s);
    for (const auto& e : sampling["levels"])
      std::printf(" %s %+.2f%%", e["name"].get<std::string>().c_str(),
                  100 * e["relative_error"].get<double>());
    std::printf("\n");
  }
}

int run_simulate(const SimulateArgs& a) {
  const SimulatePlan p = plan_simulation(a);
  Simulators s = make_simulators(a, p);
  const Streamed c = stream_trace(a, p, s);
  if (s.sweep) {
    report_sweep(a, p, s, c);
    return 0;
  }
  const nlohmann::json out = hierarchy_json(a, p, s, c);
  if (a.json)
    std::printf("%s\n", out.dump(2).c_str());
  else
    print_hierarchy(a, p, s, c, out);
  return 0;
}

}  // namespace

void add_simulate(CLI::App& app, Action& action) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sub =
      app.add_subcommand("simulate", "Run the cache simulator on an address trace (din or binary)");
  sub->footer(
      "Examples:\n"
      "  raycurve simulate --trace t.din            (this machine's caches, as hwloc reports them)\n"
      "  raycurve simulate --trace t.din --cache L1=48K:12:64 --cache L2=1M:8:64:plru\n"
      "  raycurve simulate --trace t.din --sweep sizes=1K..512K,ways=1,2,4,line=16 --json\n"
      "  raycurve simulate --trace t.bin --cache L1=32K:8:64 --sample-sets 1/16\n"
      "  zcat t.din.gz | raycurve simulate --trace - --cache L1=48K:12:64   (or --trace t.din.gz)\n"
      "  valgrind --tool=lackey --trace-mem=yes PROG 2>&1 >/dev/null | raycurve simulate --trace-format "
      "lackey "
      "--trace -\n"
      "Cache spec: NAME=SIZE:WAYS:LINE[:POLICY]; SIZE with K/M/G; WAYS a number or 'full'; POLICY lru "
      "(default),\n"
      "plru, fifo or random. Levels are listed from the top. Traces: DineroIV's extended din 'r|w|i|m|c|v\n"
      "HEXADDR HEXSIZE' or traditional din 'LABEL HEXADDR', valgrind lackey's output, or raycurve's binary\n"
      "format (see docs/simulator.md); instruction fetches are skipped and counted. With --sample-sets 1/N "
      "only 1/N of the sets are simulated and the counts\n"
      "scaled (the top level's accesses are counted in full), and the estimate's error against a full\n"
      "run is reported with the speed-up. The trace is read and parsed on a thread of its own, alongside\n"
      "the simulation: simulate_seconds excludes it, read_seconds gives its time, and elapsed_seconds the\n"
      "whole.");
  sub->add_option("--trace", args->trace,
                  "Trace file, - for standard input; gzip-compressed ones are read as they are")
      ->type_name("FILE")
      ->required();
  sub->add_option("--trace-format", args->format,
                  "din, lackey (valgrind --tool=lackey --trace-mem=yes) or bin (default: detected from the "
                  "file's first bytes)")
      ->type_name("{din,lackey,bin}");
  add_old_name(sub, "--format", args->format, "--trace-format");
  sub->add_option("--skip", args->skip,
                  "Simulate the first N data accesses as a warm-up, without counting them")
      ->type_name("N");
  sub->add_option("--limit", args->limit, "Count N data accesses (after any --skip) and stop")
      ->type_name("N");
  sub->add_option("--policy", args->policy,
                  "Without --cache: the replacement policy of this machine's levels (default lru)")
      ->type_name("{lru,plru,fifo,random}");
  sub->add_option("--cache", args->caches,
                  "A level, from the top: NAME=SIZE:WAYS:LINE[:POLICY] (repeat per level)")
      ->type_name("NAME=SIZE:WAYS:LINE[:POLICY]");
  sub->add_option("--inclusion", args->inclusion, "non-inclusive (default), inclusive or exclusive")
      ->type_name("{non-inclusive,inclusive,exclusive}");
  sub->add_option("--sample-sets", args->sample, "Simulate 1/N of the sets (N = 1..64) and report the error")
      ->type_name("N");
  sub->add_option("--sweep", args->sweep, "LRU sweep in one pass: sizes=A..B|list,ways=list,line=N")
      ->type_name("sizes=A..B,ways=W,line=N");
  sub->add_option("--seed", args->seed, "Seed of random replacement (default 1)")->type_name("N");
  sub->add_option("--threads", args->threads,
                  "Simulate on N threads, each a partition of every level's sets (exact counts; without "
                  "miss classification)")
      ->type_name("N");
  sub->add_flag("--read-first", args->read_first,
                "Read and parse the whole trace before simulating (16 bytes of memory per access), so "
                "that the simulation has the cores to itself");
  sub->add_flag("--classify", args->classify,
                "Split the misses into compulsory, capacity and conflict (1.6-2.6x the time on programs' "
                "traces; one thread)");
  sub->add_flag("--no-classify", args->no_classify, "No split of the misses: the default");
  sub->add_flag("--json", args->json, "Print one JSON object instead of the table");
  sub->callback([args, sub, &action] {
    args->inclusion_given = sub->count("--inclusion") > 0;
    args->seed_given = sub->count("--seed") > 0;
    action = [args] { return run_simulate(*args); };
  });
}

}  // namespace raycurve::cli
