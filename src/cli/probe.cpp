// raycurve probe: what this machine offers for measurement: its caches (hwloc, checked), the simulator
// hierarchy they give, hardware counters (libpfm4 + perf_event) or why there are none, software counters,
// and the facts of the measurement protocol.
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "raycurve/counters.hpp"
#include "raycurve/error.hpp"
#include "raycurve/latency.hpp"
#include "raycurve/selfcheck.hpp"
#include "raycurve/topology.hpp"

namespace raycurve::cli {

namespace {

struct ProbeArgs {
  bool json = false, fixed_addresses = false, no_chases = false;
  std::string pause_sizes;  // empty: the chase past the last level
  std::string pauses;       // empty: kDefaultPausesNs
};

nlohmann::json software_check() {
  CounterGroup g(software_events());
  if (!g.ok()) return {{"ok", false}, {"reason", g.reason()}};
  g.start();
  volatile uint64_t acc = 0;
  for (uint64_t i = 0; i < 2000000; ++i) acc = acc + i * i;
  g.stop();
  nlohmann::json values = nlohmann::json::object();
  bool ok = true;
  for (const CounterValue& v : g.read()) {
    values[v.key] = to_json(v);
    ok = ok && v.flags.empty();
  }
  return {{"ok", ok}, {"events", values}};
}

// The pause test's pauses and sizes asked for, checked before anything is measured.
struct PauseRequest {
  std::vector<double> pauses = kDefaultPausesNs;
  std::vector<uint64_t> sizes;  // none: at the size of the chase past the last level
};

PauseRequest pause_request(const ProbeArgs& a) {
  PauseRequest r;
  if (!a.pauses.empty()) {
    r.pauses.clear();
    for (uint32_t ns : parse_uint_list(a.pauses, "--pauses", 0, 10000)) r.pauses.push_back(ns);
    check_pauses(r.pauses, "--pauses: ");
  }
  if (!a.pause_sizes.empty()) r.sizes = parse_size_list(a.pause_sizes, "--pause-sizes");
  if (a.no_chases && (!a.pause_sizes.empty() || !a.pauses.empty()))
    throw UsageError(std::string(a.pause_sizes.empty() ? "--pauses" : "--pause-sizes") +
                     ": no pause test is taken with --no-chases");
  for (uint64_t s : r.sizes)
    if (!chase_allowed(s))
      throw UsageError("--pause-sizes: " + sim::size_text(s) + " is more than a chase may take (at most " +
                       sim::size_text(kMaxChaseBytes) + " and a quarter of this machine's memory)");
  return r;
}

// What probe found: the caches, the hierarchy simulated from them, the counters with their self-check,
// the miss costs and the pause tests, as its JSON holds them (`j`).
struct ProbeFindings {
  Topology topo;
  SimulatedHierarchy sim;
  CounterSupport counters;
  SelfCheck check;
  MissCosts costs;
  std::vector<PauseTest> paused;
  std::string pause_reason;
  nlohmann::json j;
};

ProbeFindings probe_machine(const ProbeArgs& a, const PauseRequest& request) {
  const int cpu = pin_to_current_cpu();
  const Topology topo = discover_topology(cpu);
  const SimulatedHierarchy sim = to_simulated(topo, sim::Policy::lru);
  const ChaseOptions line = chase_options_for(sim.levels);
  for (uint64_t s : request.sizes)
    if (s / line.line < 2)
      throw UsageError("--pause-sizes: " + sim::size_text(s) + " is under two lines of " +
                       std::to_string(line.line) + " bytes");
  Progress progress("probe");
  const int stages = a.no_chases ? 1 : 3;
  progress.update(0, stages, "(counters and their self-check)");
  const CounterSupport counters = counter_support();
  nlohmann::json j = to_json(topo);
  nlohmann::json levels = nlohmann::json::array();
  for (const auto& l : sim.levels) levels.push_back(sim::to_string(l));
  j["simulated"] = {{"levels", levels}, {"notes", sim.notes}};
  j["counters"] = to_json(counters);
  j["counters"]["software"] = software_check();
  j["counters"]["read_cost"] = read_costs(counters, hardware_events(counters));
  const SelfCheck check = run_self_check(sim.levels, counters);
  j["counters"]["self_check"] = to_json(check);
  j["protocol"] = to_json(protocol_facts());
  if (!a.no_chases) progress.update(1, stages, "(pointer chases through each level and past the last)");
  const MissCosts costs = a.no_chases ? skipped_miss_costs(sim.levels) : measure_miss_costs(sim.levels, 0);
  j["miss_costs"] = to_json(costs);
  // The pause test at each size asked for, by default at the size of the chase past the last level,
  // where a shared cache's lines are the first to be lost in time.
  std::vector<PauseTest> paused;
  std::string pause_reason;
  if (!a.no_chases) progress.update(2, stages, "(pause tests)");
  if (!request.sizes.empty()) {
    for (uint64_t s : request.sizes) paused.push_back(pause_test(s, request.pauses, line));
  } else if (costs.reason.empty()) {
    paused.push_back(pause_test(costs.beyond.bytes, request.pauses, line));
  } else {
    pause_reason = "not taken: " + costs.reason;
  }
  progress.finish();
  j["pause_tests"] = nlohmann::json::array();
  for (const PauseTest& t : paused) j["pause_tests"].push_back(to_json(t));
  if (!pause_reason.empty()) j["pause_tests_reason"] = pause_reason;
  return {topo, sim, counters, check, costs, std::move(paused), pause_reason, std::move(j)};
}

void print_caches(const ProbeFindings& found) {
  const Topology& topo = found.topo;
  const SimulatedHierarchy& sim = found.sim;
  std::printf("caches (%s, processing unit %d):\n", topo.source.c_str(), topo.pu);
  for (const CacheInfo& c : topo.caches) {
    std::string flags;
    for (const auto& f : c.flags) flags += (flags.empty() ? "  [" : ", ") + f;
    if (!flags.empty()) flags += "]";
    std::printf("  L%u %-11s %10llu bytes  %3u-byte lines  %s ways  shared by %u%s\n", c.level,
                cache_type_name(c.type), static_cast<unsigned long long>(c.size), c.line,
                c.ways < 0    ? "full"
                : c.ways == 0 ? "unknown"
                              : std::to_string(c.ways).c_str(),
                c.shared_by, flags.c_str());
  }
  for (const auto& f : topo.flags) std::printf("  note: %s\n", f.c_str());
  std::printf("simulated hierarchy:");
  for (const auto& l : sim.levels) std::printf(" %s", sim::to_string(l).c_str());
  std::printf("%s\n", sim.levels.empty() ? " none" : "");
  for (const auto& n : sim.notes) std::printf("  %s\n", n.c_str());
}

void print_counters(const ProbeFindings& found) {
  const CounterSupport& counters = found.counters;
  const SelfCheck& check = found.check;
  const nlohmann::json& j = found.j;
  std::printf("hardware counters: %s\n",
              counters.reason.empty() ? "available" : ("unavailable: " + counters.reason).c_str());
  std::printf("  libpfm %s, PMU %s, event table %s\n", counters.libpfm_version.c_str(),
              counters.pmu ? (counters.pmu->name + " (" + counters.pmu->description + ", " +
                              std::to_string(counters.pmu->counters) + " counters)")
                                 .c_str()
                           : "none detected",
              counters.family.c_str());
  for (const EventChoice& e : counters.hardware)
    std::printf("  %-22s %s\n", e.key.c_str(),
                e.encoded.empty() ? ("(not encodable: " + e.request + ")").c_str() : e.encoded.c_str());
  const auto sw = j["counters"]["software"];
  std::printf("software counters: %s\n",
              sw["ok"].get<bool>()
                  ? "working"
                  : ("failed: " + sw.value("reason", std::string("flagged values"))).c_str());
  {
    // "reading a group: software (4 events) 0.9 us by read(); hardware (6 events) 28.1 us by read(), 354.2
    // us by rdpmc"
    std::string text;
    for (const char* kind : {"software", "hardware"}) {
      const nlohmann::json& c = j["counters"]["read_cost"][kind];
      if (!c.contains("read_us")) continue;
      char part[160];
      std::snprintf(part, sizeof part, "%s%s (%d events) %.1f us by read()", text.empty() ? "" : "; ", kind,
                    c["events"].get<int>(), c["read_us"].get<double>());
      text += part;
      if (c["user_us"].is_number()) {
        std::snprintf(part, sizeof part, ", %.1f us by rdpmc%s", c["user_us"].get<double>(),
                      c["user_us"].get<double>() > c["read_us"].get<double>()
                          ? " (slower than the system call: trapped, as by a hypervisor)"
                          : "");
        text += part;
      }
    }
    if (!text.empty()) std::printf("reading a counter group: %s\n", text.c_str());
  }
  std::printf("known-answer self-check (%s): %s\n", check.l1.c_str(),
              !check.ran       ? check.reason.c_str()
              : check.passed() ? "passed"
                               : "FAILED");
  for (const SelfCheckCase& c : check.cases)
    std::printf("  %-10s %8llu loads  predicted %8llu  measured %s  %s\n", c.name.c_str(),
                static_cast<unsigned long long>(c.loads), static_cast<unsigned long long>(c.predicted),
                c.measured ? std::to_string(*c.measured).c_str() : ("- (" + c.reason + ")").c_str(),
                c.pass ? "ok" : "off");
}

void print_latency(const ProbeFindings& found) {
  const MissCosts& costs = found.costs;
  if (!costs.reason.empty()) {
    std::printf("load latency: not measured (%s)\n", costs.reason.c_str());
  } else {
    std::printf(
        "load latency (pointer chases over %u-byte lines, dependent and, in brackets, the floor of\n"
        "independent chains at once; a miss costs the next chase less its own):\n",
        costs.line);
    for (const LevelMissCost& l : costs.levels)
      std::printf("  %8s held by %-4s %7.1f ns (%5.2f)  a miss there %6.1f ns (%5.2f)%s\n",
                  sim::size_text(l.resident.bytes).c_str(), l.level.c_str(), l.resident.ns_per_load,
                  l.resident.overlapped_ns_per_load, l.ns_per_miss, l.overlapped_ns_per_miss,
                  l.flags.empty() ? "" : ("  [" + l.flags[0] + "]").c_str());
    const ChaseResult& b = costs.beyond;
    const std::string pages =
        b.bytes >= (uint64_t{2} << 20) && b.huge_page_bytes >= 0
            ? "  (" + std::to_string(int(100.0 * double(b.huge_page_bytes) / double(b.bytes) + 0.5)) +
                  "% on 2 MB pages)"
            : "";
    std::printf("  %8s past %-6s %7.1f ns (%5.2f at %d chains)%s\n", sim::size_text(b.bytes).c_str(),
                costs.levels.back().level.c_str(), b.ns_per_load, b.overlapped_ns_per_load,
                b.overlapped_chains, pages.c_str());
  }
  for (const PauseTest& t : found.paused) {
    std::printf("pause test (a %s ring chased with a dependent pause after each load, taken off):\n",
                sim::size_text(t.bytes).c_str());
    for (const PausedReading& r : t.readings)
      std::printf("  pause %6.1f ns  a load %7.1f ns  a lap %7.2f ms\n", r.pause_ns, r.ns_per_load, r.lap_ms);
    std::printf("  %s\n", t.verdict.c_str());
  }
  if (!found.pause_reason.empty()) std::printf("pause test: %s\n", found.pause_reason.c_str());
}

void print_protocol(const ProbeFindings& found) {
  const nlohmann::json& j = found.j;
  const auto p = j["protocol"];
  std::printf(
      "protocol: %s, pinned to CPU %d, perf_event_paranoid %s, NMI watchdog %s, THP %s, hypervisor %s,\n"
      "  address randomization %s\n",
      p["kernel"].get<std::string>().c_str(), p["pinned_cpu"].get<int>(),
      p["perf_event_paranoid"].is_null() ? "unknown"
                                         : std::to_string(p["perf_event_paranoid"].get<int>()).c_str(),
      p["nmi_watchdog"].get<std::string>().c_str(), p["transparent_hugepages"].get<std::string>().c_str(),
      p["hypervisor"].get<bool>() ? "yes" : "no", p["address_randomization"].get<std::string>().c_str());
}

int run_probe(const ProbeArgs& a) {
  const PauseRequest request = pause_request(a);
  if (a.fixed_addresses) run_again_with_fixed_addresses();  // returns in the image it starts
  const ProbeFindings found = probe_machine(a, request);
  if (a.json) {
    std::printf("%s\n", found.j.dump(2).c_str());
    return 0;
  }
  print_caches(found);
  print_counters(found);
  print_latency(found);
  print_protocol(found);
  return 0;
}

}  // namespace

void add_probe(CLI::App& app, Action& action) {
  auto args = std::make_shared<ProbeArgs>();
  CLI::App* sub =
      app.add_subcommand("probe", "Show the caches, counters and measurement facts of this machine");
  sub->footer(
      "Caches come from hwloc for the CPU this process is pinned to, with implausible values flagged (e.g. "
      "an\n"
      "L3 over 256 MB per processing unit); the simulated hierarchy says what it assumes. Hardware counters "
      "are\n"
      "encoded with libpfm4 from one event table per PMU family and opened with perf_event_open; when that "
      "is\n"
      "impossible the reason is given (no PMU, not permitted, unknown event). Software counters are checked\n"
      "through the same path. Before hardware cache counts are trusted, a known-answer self-check runs "
      "three\n"
      "pointer chases (a stream over 4x the L1, 2 x ways lines in one set, ways/2 lines in one set) and "
      "holds\n"
      "the L1 event against the simulator's prediction for the same addresses. Load latency: a random\n"
      "single-cycle pointer chase inside each simulated level and one past the last (4x its size) give\n"
      "what a miss at each level costs here, as raycurve run's calibrated cost model uses it. The pause "
      "test\n"
      "chases the ring past the last level again with a dependent pause of 0 to 200 ns after each load: "
      "where\n"
      "the time per load grows with the pause, this machine loses cached lines at a rate in time (other\n"
      "tenants of a shared cache), and one chain's latency there says how fast it laps, not where data "
      "lives.\n"
      "--pause-sizes takes it at other sizes, e.g. 2M,4M,8M,64M, to see which sizes lose their lines.\n"
      "--no-chases leaves out the latency chases and the pause test: caches and counters in about a second.");
  sub->add_flag(
      "--json", args->json,
      "Print one JSON object: caches, simulated, counters (with software and self_check), protocol, "
      "miss_costs, pause_tests");
  sub->add_flag("--fixed-addresses", args->fixed_addresses, kFixedAddressesHelp);
  sub->add_flag("--no-chases", args->no_chases,
                "Skip the load-latency chases and the pause test (most of probe's time): caches, counters "
                "and the counters' self-check only, in about a second; miss_costs and pause_tests then say "
                "why they are empty");
  sub->add_option("--pause-sizes", args->pause_sizes,
                  "Ring sizes for the pause test, e.g. 2M,4M,8M,64M (default: the chase past the last "
                  "level)")
      ->type_name("SIZE,...");
  sub->add_option("--pauses", args->pauses,
                  "The pause test's pauses in ns, from 0 ascending, at most 10000 (default 0,25,50,100,200)")
      ->type_name("NS,...");
  sub->callback([args, &action] { action = [args] { return run_probe(*args); }; });
}

}  // namespace raycurve::cli
