// The command line as users run it: the real binary, its stdout, stderr and exit status.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "raycurve/report.hpp"
#include "raycurve/sim/spec.hpp"
#include "support.hpp"

namespace fs = std::filesystem;

namespace {

using namespace raycurve::test;

size_t lines(const std::string& s) {
  return size_t(std::count(s.begin(), s.end(), '\n'));
}

}  // namespace

TEST_CASE("raycurve --version prints the version and the commit the build compiled, as reports record them",
          "[cli]") {
  const auto r = run({"--version"});
  CHECK(r.status == 0);
  CHECK(r.err.empty());
  INFO(r.out);
  CHECK(lines(r.out) == 1);
  // "raycurve VERSION (commit COMMIT)\n", as the reports record both.
  const std::string expected = std::string("raycurve ") + raycurve::raycurve_version() + " (commit " +
                               raycurve::build_commit() + ")\n";
  CHECK(r.out == expected);
  const std::string version = raycurve::raycurve_version();
  CHECK(std::count(version.begin(), version.end(), '.') == 2);
  const std::string commit = raycurve::build_commit();
  CHECK((commit == "unknown" || (commit.size() >= 12 && commit.find_first_not_of("0123456789abcdef") >= 12)));
  // A subcommand's --version is not one.
  CHECK(run({"probe", "--version"}).status == 2);
}

TEST_CASE("curve encodes and decodes the thesis's worked example", "[cli]") {
  auto r = run({"curve", "--layout", "hilbert", "--order", "2", "--encode", "3,1,2"});
  CHECK(r.status == 0);
  CHECK(r.out == "20\n");
  r = run({"curve", "--layout", "hilbert", "--order", "2", "--decode", "20"});
  CHECK(r.out == "3,1,2\n");
  CHECK(run({"curve", "--layout", "morton", "--order", "21", "--encode", "2097151,2097151,2097151"}).out ==
        "9223372036854775807\n");
  CHECK(run({"curve", "--layout", "scanline", "--order", "3", "--encode", "1,2,3"}).out ==
        std::to_string(1 + 2 * 8 + 3 * 64) + "\n");
  CHECK(run({"curve", "--layout", "bricked", "--brick", "2", "--order", "2", "--decode", "4"}).out ==
        "0,0,1\n");
}

TEST_CASE("curve --dims prints every voxel once, in increasing offset", "[cli]") {
  for (const char* curve : {"scanline", "morton", "hilbert", "bricked"}) {
    const Args brick = std::string(curve) == "bricked" ? Args{"--brick", "2"} : Args{};
    const auto r = run(Args{"curve", "--layout", curve, "--dims", "5,3,6"} + brick);
    INFO(curve);
    REQUIRE(r.status == 0);
    std::istringstream in(r.out);
    std::string line;
    std::getline(in, line);
    CHECK(line == "offset,x,y,z");
    std::set<std::string> voxels;
    long expected = 0;
    while (std::getline(in, line)) {
      const auto comma = line.find(',');
      CHECK(std::stol(line.substr(0, comma)) == expected++);
      voxels.insert(line.substr(comma + 1));
    }
    CHECK(expected == 5 * 3 * 6);
    CHECK(voxels.size() == 5 * 3 * 6);
  }
}

TEST_CASE("Bad usage exits 2 with one line naming the option", "[cli]") {
  const struct {
    const char* args;
    const char* mentions;
  } cases[] = {
      {"curve --layout hilbert --dims 0,4,4", "--dims"},
      {"curve --layout hilbert --dims 4,4", "--dims"},
      {"curve --layout hilbert --dims 4,4,x", "--dims"},
      {"curve --layout hilbert --dims 4,4,2097153", "--dims"},
      {"curve --layout hilbert --dims -4,4,4", "--dims"},
      {"curve --layout peano --dims 4,4,4", "--layout"},
      {"curve --layout hilbert --order 22 --encode 1,1,1", "--order"},
      {"curve --layout hilbert --order 2 --encode 4,0,0", "--encode"},
      {"curve --layout hilbert --order 2 --decode 64", "--decode"},
      {"curve --layout hilbert --order 2", "--encode"},
      {"curve --layout bricked --dims 4,4,4 --brick 3", "--brick"},
      {"curve --dims 4,4,4", "--layout is required"},
      {"curve --layout hilbert --dims 4,4,4 --brick 2", "--brick applies to --layout bricked, not hilbert"},
      {"coherence --layout scanline,hilbert --brick 4", "--brick applies to the bricked layout"},
      {"coherence --radii 70", "--radii"},
      {"coherence --dims 8,8,8 --radii 4", "--radii"},
      {"coherence --samples nan", "--samples"},
      {"coherence --layout zorder", "--layout"},
      {"run --samples 0", "--samples"},
      {"simulate --trace x.din --cache L1=32K:8:64 --sweep sizes=1K,ways=1,line=16", "either"},
      {"simulate --trace x.din --policy mru", "--policy: 'mru'"},
      {"simulate --trace x.din --policy plru --cache L1=32K:8:64", "--policy applies"},
      {"simulate --trace x.din --cache L1=32K:0:64", "WAYS is zero"},
      {"simulate --trace x.din --cache L1=32K:8:48", "not a power of two"},
      {"simulate --trace x.din --cache L1=33K:64:64", "divide into sets"},
      {"simulate --trace x.din --cache L1=garbage", "L1=garbage"},
      {"simulate --trace x.din --cache L1=32K:8:64 --inclusion sometimes",
       "--inclusion: unknown inclusion 'sometimes'"},
      {"simulate --trace x.din --sweep sizes=1K..4K,ways=3,line=16",
       "--sweep: sweep 'sizes=1K..4K,ways=3,line=16': 1024 bytes do not divide into sets of 3 ways"},
      {"simulate --trace x.din --cache L1=99999999999999999999K:8:64", "too large"},
      {"simulate --trace x.din --cache L1=32K:8:64 --sample-sets 1/0", "--sample-sets"},
      {"simulate --trace x.din --cache L1=32K:8:64 --sample-sets half", "--sample-sets"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1", "line="},
      // What only a hierarchy has is refused with a sweep, not ignored.
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --sample-sets 1/4",
       "--sample-sets applies to hierarchies, not to --sweep"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --sample-sets 1/1",
       "--sample-sets applies to hierarchies, not to --sweep"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --policy fifo",
       "--policy applies to hierarchies, not to --sweep (a sweep is LRU)"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --inclusion non-inclusive",
       "--inclusion applies to hierarchies, not to --sweep"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --seed 3", "--seed applies to hierarchies"},
      {"simulate --trace x.din --cache L1=32K:8:64 --cache L2=1M:8:64:plru --seed 3",
       "--seed applies to random replacement, which no level here uses"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --no-classify",
       "--no-classify applies to hierarchies"},
      {"simulate --trace x.din --sweep sizes=1K,ways=1,line=16 --classify",
       "--classify applies to hierarchies"},
      {"simulate --trace x.din --cache L1=32K:8:64 --classify --no-classify",
       "give --classify or --no-classify, not both"},
      {"simulate --trace x.din --cache L1=32K:8:64 --trace-format elf", "--trace-format"},
      {"render --scene engine", "--out"},
      {"render --out x.png", "--scene"},
      {"render --scene teapot --out x.png", "--scene"},
      {"render --scene engine --camera 17 --out x.png", "--camera"},
      {"render --scene engine --step nan --out x.png", "--step"},
      {"render --scene engine --out x.png --trace-scope voxels", "--trace-scope needs --trace"},
      {"render --scene engine --out x.png --trace t.din --trace-scope index", "--trace-scope: 'index'"},
      {"render --scene engine --step inf --out x.png", "--step"},
      {"render --scene engine --step -1 --out x.png", "--step"},
      {"render --scene engine --image 0,10 --out x.png", "--image"},
      {"render --scene engine --image 10 --out x.png", "--image"},
      {"render --scene engine --filter bicubic --out x.png", "--filter"},
      {"render --scene engine --rays curly --out x.png", "--rays"},
      {"render --scene engine --gradient precomputed --out x.png", "rgba32f"},
      {"render --scene engine --seed -3 --out x.png", "--seed"},
      {"render --scene engine --threads 0 --out x.png", "--threads"},
      // An option that would change nothing is refused, not ignored.
      {"render --scene engine --brick 4 --out x.png", "--brick applies to --layout bricked, not scanline"},
      {"render --scene engine --layout hilbert --brick 8 --out x.png", "--brick applies to --layout bricked"},
      {"render --scene engine --seed 5 --out x.png", "--seed applies to --rays scatter"},
      {"render --scene engine --rays bent --seed 5 --out x.png", "not bent"},
      {"render --scene engine --trace-format bin --out x.png", "--trace-format needs --trace"},
      {"render --scene engine --threads 2 --trace t.din --out x.png",
       "--threads 2: a traced render runs on one"},
      {"render --scene engine --dims 4,4,4 --type uint8 --out x.png", "--dims and --type apply to a raw"},
      {"render --volume v.nrrd --type uint8 --out x.png", "--dims and --type apply to a raw"},
      {"run --image nan,4", "--image"},
      {"run --image -1,4", "--image"},
      {"run --image 99999,4", "--image"},
      {"run --shard -1/2", "--shard"},
      {"run --shard 1/0", "--shard"},
      {"run --shard 1/2/3", "--shard"},
      {"run --cameras -1", "--cameras"},
      {"run --cameras 1,,2", "--cameras"},
      {"run --repetitions nan", "--repetitions"},
      {"run --repetitions 1e3", "--repetitions"},
      {"run --sweep thesis --cache L1=32K:8:64", "--cache"},
      {"run --quick --cache L2=512K:8:64:fifo", "--cache: L2=512K:8:64:fifo names a policy"},
      {"run --sweep thesis --quick --spacing 2", "--spacing: not with --quick"},
      {"run --sweep thesis --image 8,8 --spacing 2", "--spacing: not with --image"},
      {"run --sweep thesis --spacing 0", "--spacing: 0 is out of range"},
      {"run --sweep thesis --spacing -1", "--spacing: -1 is out of range"},
      {"run --sweep thesis --spacing nan", "--spacing: 'nan' is not a finite number"},
      {"run --spacing 1", "--spacing: only with --sweep thesis"},
      {"run --study density", "--study: only with --sweep thesis"},
      {"run --sweep thesis --spacings 1,2", "--spacings: only with --study density"},
      {"run --sweep thesis --bend-degrees 1", "--bend-degrees: only with --study density"},
      {"run --sweep thesis --study sizes", "--study: unknown study 'sizes' (expected density)"},
      {"run --sweep thesis --study density --spacings 0", "--spacings: 0 is out of range"},
      {"run --sweep thesis --study density --spacings 2,nan", "--spacings: 'nan' is not a finite number"},
      {"run --sweep thesis --study density --scene engine --spacings 400",
       "--spacings: 400 leaves at most one ray"},
      {"run --sweep thesis --study density --scene engine --rays straight --bend-degrees 1",
       "--bend-degrees: the study's rays (--rays) have no bent rays"},
      {"run --sweep thesis --study density --scene engine --spacings 4,2 --spacing 3", "--spacing: 3, where"},
      {"run --sweep thesis --study density --scatter-every 0", "--scatter-every"},
      {"run --sweep thesis --study density --image 8,8", "--image: not with --study"},
      {"run --sweep thesis --study density --quick", "--quick: not with --study"},
      {"run --sweep thesis --study density --shard 0/2", "--shard: not with --study"},
      {"run --sweep thesis --repetitions 5", "--repetitions: not with --sweep thesis"},
      {"run --sweep thesis --samples 400", "--samples: not with --sweep thesis"},
      {"run --sweep thesis --order back-to-back", "--order: not with --sweep thesis"},
      {"run --sweep thesis --no-chases", "--no-chases: not with --sweep thesis"},
      {"run --order shuffled", "--order: unknown value 'shuffled' (expected round-robin or back-to-back)"},
      // More state than any machine's memory: refused before anything is allocated or rendered.
      {"run --quick --cache L2=1024G:1:2 --out never.json", "L2=1024G:1:2:lru"},
      {"simulate --trace never.din --cache L1=1024G:1:2", "GiB of state to simulate"},
      {"simulate --trace never.din --sweep sizes=1K,1024G,ways=1,line=2", "sweep up to 1024G"},
      {"run --sweep thesis --layout peano", "--layout"},
      {"compare a.json b.json --threshold inf", "--threshold"},
      {"compare a.json b.json --threshold -0.1", "--threshold"},
      {"render --scene engine --camera -1 --out x.png", "--camera"},
      {"render --scene engine --step 1e-9 --out x.png", "--step"},
      {"render --scene engine --seed 18446744073709551616 --out x.png", "--seed"},
      {"nosuchcommand", "nosuchcommand"},
      {"", "subcommand"},
  };
  for (const auto& c : cases) {
    const auto r = run(words(c.args));
    INFO(c.args << " -> " << r.err);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
  }
}

TEST_CASE("Every error is one printable line, whatever bytes it quotes", "[cli]") {
  // An escape sequence in an unknown subcommand's name: written out, not sent to the terminal.
  auto r = run({"bo\x1b[31mgus"});
  CHECK(r.status == 2);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("'bo\\x1b[31mgus'") != std::string::npos);
  CHECK(r.err.find('\x1b') == std::string::npos);
  // A line break in a file name, quoted back by the error: still one line.
  r = run({"simulate", "--cache", "L1=1K:1:64", "--trace", "/nonexistent/a\nb"});
  INFO(r.err);
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("/nonexistent/a b: cannot open") != std::string::npos);
}

TEST_CASE("--help explains each subcommand and exits 0", "[cli]") {
  for (const char* args :
       {"--help", "run --help", "curve --help", "coherence --help", "simulate --help", "render --help",
        "probe --help", "compare --help", "merge --help", "pool --help"}) {
    const auto r = run(words(args));
    INFO(args);
    CHECK(r.status == 0);
    CHECK(r.out.find("Usage") != std::string::npos);
  }
  CHECK(run({"--help"}).out.find("coherence") != std::string::npos);
  // compare's help names every part it compares.
  CHECK_THAT(run({"compare", "--help"}).out,
             Catch::Contains("context.miss_costs") && Catch::Contains("speed_vs_error") &&
                 Catch::Contains("run --sweep thesis") && Catch::Contains("cost_model"));
}

TEST_CASE("coherence writes its JSON report and prints tables", "[cli]") {
  const fs::path report = scratch() / "coherence.json";
  const auto r =
      run({"coherence", "--dims", "32,32,20", "--radii", "1,2", "--samples", "50", "--out", report.string()});
  REQUIRE(r.status == 0);
  CHECK(r.out.find("hilbert") != std::string::npos);
  const auto j = nlohmann::json::parse(slurp(report));
  CHECK(j.at("schema") == "raycurve-report/1");
  CHECK(j.at("results").size() == 4 * 2);
  const auto printed = nlohmann::json::parse(
      run({"coherence", "--dims", "32,32,20", "--radii", "1,2", "--samples", "50", "--json"}).out);
  CHECK(printed.at("results") == j.at("results"));
}

TEST_CASE("Where hwloc finds no caches run simulates nothing and its summary says so", "[cli]") {
  // Without hwloc's x86 backend a machine whose kernel does not list its caches (this VM) has none.
  const fs::path report = scratch() / "run-no-caches" / "report.json";
  const auto r = run({"run", "--quick", "--no-chases", "--layout", "scanline", "--filter", "trilinear",
                      "--rays", "straight", "--out", report.string()},
                     {{"HWLOC_COMPONENTS=-x86"}});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(slurp(report));
  const auto& caches = j.at("context").at("caches");
  const bool none = std::none_of(caches.begin(), caches.end(),
                                 [](const nlohmann::json& c) { return c.at("type") != "instruction"; });
  const size_t at = r.out.find("\nscanline  trilinear");
  REQUIRE(at != std::string::npos);
  const std::string row = r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1);
  if (none) {
    CHECK(r.out.find("\nsimulated hierarchy: none, under lru and plru\n  no caches: hwloc found no data or "
                     "unified cache above processing unit ") != std::string::npos);
    const auto& flags = j.at("context").at("topology_flags");
    CHECK(std::find(flags.begin(), flags.end(), "no_caches_found") != flags.end());
    for (const auto& e : j.at("results")) CHECK(e.at("simulated").at("lru").is_null());
    // Every simulated column a "-", not a zero: nothing was simulated.
    std::istringstream fields(row);
    std::string l, f, ns, cell;
    fields >> l >> f >> ns;
    for (int k = 0; k < 4; ++k) {
      fields >> cell;
      CHECK(cell == "-");
    }
  } else {
    CHECK(r.out.find("\nsimulated hierarchy: L1=") != std::string::npos);
  }
}

TEST_CASE("run writes a report with results and prints its path", "[cli]") {
  const fs::path report = scratch() / "run" / "report.json";
  // Without the chases, which take most of a quick run's time (the schema test below takes them).
  const auto r = run({"run", "--quick", "--no-chases", "--out", report.string()});
  REQUIRE(r.status == 0);
  CHECK(r.out.find("report: " + report.string()) != std::string::npos);
  CHECK(r.out.find("calibrated cost model: none (no miss costs: skipped by --no-chases)\n") !=
        std::string::npos);
  CHECK(nlohmann::json::parse(slurp(report))["context"]["miss_costs"]["reason"] == "skipped by --no-chases");
  CHECK(r.out.find("L1 miss/filter app") != std::string::npos);
  const auto j = nlohmann::json::parse(slurp(report));
  CHECK(j.at("schema") == "raycurve-report/1");
  CHECK(j.at("partial") == false);
  const auto& c = j.at("context");
  CHECK(c.contains("git_commit"));
  CHECK(c.at("caches").is_array());
  CHECK(c.at("counters").contains("available"));
  // What reading the measured groups cost on this machine, recorded beside them.
  CHECK(c["counters"].at("read_cost").at("software").at("read_us").get<double>() > 0);
  // (a PMU whose group would not open as a whole gives its reason too)
  const auto& hw_cost = c["counters"]["read_cost"].at("hardware");
  CHECK((hw_cost.contains("read_us") || hw_cost.contains("reason")));
  if (!c["counters"]["available"].get<bool>()) CHECK(hw_cost.contains("reason"));
  CHECK(c.at("simulated_hierarchy").contains("lru"));
  CHECK(c.at("simulated_hierarchy").contains("plru"));
  // The summary's rows: per layout and filter, the means over its experiments, the measured ones beside the
  // simulated (or "-" without counters).
  CHECK(r.out.find("measured/filter app") != std::string::npos);
  for (const char* layout : {"scanline", "morton", "hilbert", "bricked"}) {
    double l1 = 0, l1_voxels = 0, demand = 0;
    int n = 0, measured = 0;
    for (const auto& e : j.at("results"))
      if (e.at("layout") == layout && e.at("filter") == "tricubic") {
        l1 += e["misses_per_filter_application"]["lru"]["L1"].get<double>();
        l1_voxels += e["simulated_voxels"]["lru"]["L1"]["misses"].get<double>() /
                     e["filter_applications"].get<double>();
        ++n;
        if (!e["measured"].is_null()) {
          demand += e["measured"]["l1d_demand_misses"]["value"].get<double>() /
                    e["filter_applications"].get<double>();
          ++measured;
        }
      }
    REQUIRE(n > 0);
    const std::string head = std::string(layout) + std::string(10 - std::strlen(layout), ' ') + "tricubic";
    const size_t at = r.out.find("\n" + head);
    REQUIRE(at != std::string::npos);
    std::istringstream row(r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1));
    std::string l, f, demand_text;
    double ns = 0, l1_lru = 0, l1_plru = 0, l1_vox = 0, l2_lru = 0, l2_plru = 0;
    row >> l >> f >> ns >> l1_lru >> l1_plru >> l1_vox >> l2_lru >> l2_plru >> demand_text;
    INFO(layout);
    CHECK(l1_lru == Approx(l1 / n).margin(1e-4));
    CHECK(l1_vox == Approx(l1_voxels / n).margin(1e-4));
    if (measured > 0)
      CHECK(std::stod(demand_text) == Approx(demand / measured).margin(1e-4));
    else
      CHECK(demand_text == "-");
  }
  // Where hardware counts were taken with addresses randomized, the summary says what that does to them.
  const std::string aslr = c.at("protocol").at("address_randomization");
  const bool warned =
      r.out.find("\nmeasured under address randomization (" + aslr + "): ") != std::string::npos;
  CHECK(warned == (!j.at("results")[0].at("measured").is_null() && aslr.starts_with("on")));
  // The coherence study with --quick's own 100 sampled voxels.
  REQUIRE(!j.at("coherence").empty());
  for (const auto& row : j.at("coherence")) CHECK(row.at("samples") == 100);
  // --quick: engine x 4 layouts x 2 filters x 2 ray models.
  REQUIRE(j.at("results").size() == 16);
  for (const auto& e : j.at("results")) {
    CHECK(e.at("scene") == "engine");
    CHECK(e.at("samples").get<uint64_t>() > 0);
    CHECK(e.at("filter_applications") == 7 * e.at("samples").get<uint64_t>());
    CHECK(e.at("time").at("median_s").get<double>() > 0);
    CHECK(e.at("time").at("repetitions") == 1);
    CHECK(e.at("software").at("task-clock").at("value").get<uint64_t>() > 0);
    if (e.at("measured").is_null()) CHECK(e.at("measured_reason").is_string());
    for (const char* policy : {"lru", "plru"}) {
      INFO(policy);
      const double l1 = e.at("misses_per_filter_application").at(policy).at("L1").get<double>();
      CHECK(l1 > 0);
      // Every load: the voxels and at least the transfer function's two entries a sample; beside them
      // the voxels alone.
      CHECK(e.at("simulated").at(policy).at("L1").at("accesses").get<uint64_t>() >=
            e.at("voxel_fetches").get<uint64_t>() + 2 * e.at("samples").get<uint64_t>());
      CHECK(e.at("simulated_voxels").at(policy).at("L1").at("accesses").get<uint64_t>() ==
            e.at("voxel_fetches").get<uint64_t>());
    }
  }
  // The same experiment gives the same counts in every layout; misses differ.
  CHECK(j.at("results")[0].at("samples") == j.at("results")[4].at("samples"));
  CHECK_FALSE(j.at("coherence").empty());
  // The summary says what the simulated columns modelled, with every note of the report's context.
  std::string levels;
  for (const auto& l : c.at("simulated_hierarchy").at("lru").at("levels")) {
    const std::string spec = l.get<std::string>();
    REQUIRE(spec.size() > 4);
    CHECK(spec.substr(spec.size() - 4) == ":lru");
    levels.append(" ").append(spec, 0, spec.size() - 4);
  }
  CHECK(r.out.find("simulated hierarchy:" + levels + ", under lru and plru\n") != std::string::npos);
  for (const auto& n : c.at("simulated_hierarchy").at("lru").at("notes"))
    CHECK(r.out.find("  " + n.get<std::string>() + "\n") != std::string::npos);
}

TEST_CASE("run --cache overrides a level and says so of one no larger than the level above", "[cli]") {
  const fs::path report = scratch() / "run-cache" / "report.json";
  const auto r = run({"run", "--quick", "--layout", "scanline", "--filter", "trilinear", "--cache",
                      "L2=256K:8:64", "--cache", "L9=1K:1:64", "--samples", "150", "--out", report.string()});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(slurp(report));
  for (const char* policy : {"lru", "plru"}) {
    INFO(policy);
    const auto& h = j.at("context").at("simulated_hierarchy").at(policy);
    const std::string p = policy;
    // This machine's levels with L2 replaced (an L3 where it has one stays below it), then L9 appended.
    std::vector<std::string> levels;
    for (const auto& l : h.at("levels")) levels.push_back(l.get<std::string>());
    REQUIRE(levels.size() >= 3);
    CHECK(levels[1] == "L2=256K:8:64:" + p);
    CHECK(levels.back() == "L9=1K:1:64:" + p);
    // The note names the level just above L9: L2 here where the machine has no L3 hwloc finds plausible.
    const std::string above = levels[levels.size() - 2];
    const std::string name = above.substr(0, above.find('=')),
                      size = above.substr(above.find('=') + 1, above.find(':') - above.find('=') - 1);
    const std::string note = "L9: 1K, no larger than " + name + " above it (" + size +
                             "); simulated as given, seeing only what " + name + " misses";
    CHECK(r.out.find("  " + note + "\n") != std::string::npos);
    const auto& notes = h.at("notes");
    CHECK(std::find(notes.begin(), notes.end(), note) != notes.end());
  }
  // --samples given with --quick is taken as given.
  REQUIRE(!j.at("coherence").empty());
  for (const auto& row : j.at("coherence")) CHECK(row.at("samples") == 150);
}

TEST_CASE("Reports of run and the thesis sweep and merge and pool follow reports/schema.json",
          "[cli][schema]") {
  const fs::path quick = scratch() / "schema-quick.json", thesis = scratch() / "schema-thesis.json",
                 s0 = scratch() / "schema-s0.json", s1 = scratch() / "schema-s1.json",
                 merged = scratch() / "schema-merged.json";
  // With --fixed-addresses: the program runs again with randomization off, which its report records.
  const auto quick_run = run({"run", "--quick", "--fixed-addresses", "--out", quick.string()});
  REQUIRE(quick_run.status == 0);
  CHECK(schema_violation(quick) == "");
  const auto q = nlohmann::json::parse(slurp(quick));
  CHECK(q.at("context").at("protocol").at("address_randomization") ==
        "off for this process (ADDR_NO_RANDOMIZE)");
  CHECK(quick_run.out.find("measured under address randomization") == std::string::npos);
  CHECK(quick_run.out.find("report: " + quick.string()) != std::string::npos);  // printed once, after exec
  // Each volume size's pause test, in the report and on one line of the summary.
  for (const auto& d : q.at("context").at("miss_costs").at("last_level_by_data"))
    CHECK(d.at("paused").at("readings").size() == 2);
  CHECK(quick_run.out.find("pause test past the last level (one chain, with no pause -> 100 ns pauses): ") !=
        std::string::npos);
  CHECK(q.at("speed_vs_error").at("simulator").at("rows").size() == 4);
  // --quick's renderer study: steps 0.5, 1 and 2 under trilinear and tricubic.
  CHECK(q.at("speed_vs_error").at("renderer").at("rows").size() == 3 * 2);
  CHECK(q.at("cost_model").at("fits").size() == 2);
  // The miss costs chased on this machine, and the model calibrated with them (or why not).
  const auto& costs = q.at("context").at("miss_costs");
  CHECK(costs.at("levels").size() == q.at("context").at("simulated_hierarchy").at("lru").at("levels").size());
  const auto& calibrated = q.at("cost_model").at("calibrated");
  if (costs.at("usable").get<bool>())
    CHECK(calibrated.at("fits").size() == 2);
  else
    CHECK(calibrated.contains("reason"));
  // The summary: `raycurve summary` prints what run did; --verbose adds the details.
  const auto summary = run({"summary", quick.string()});
  REQUIRE(summary.status == 0);
  CHECK(summary.out == quick_run.out);
  const auto verbose = run({"summary", "--verbose", quick.string()});
  REQUIRE(verbose.status == 0);
  CHECK(lines(verbose.out) > lines(summary.out));
  // Priced by each volume's size: its own fits, or one line saying they would repeat the first.
  if (calibrated.contains("by_volume_size")) {
    const bool same = calibrated["by_volume_size"].at("same_as_fits").get<bool>();
    CHECK((verbose.out.find("priced at each volume's size, the same: every volume (") != std::string::npos) ==
          same);
    CHECK((verbose.out.find("the same with the last level's misses at each volume's size (") !=
           std::string::npos) == !same);
    CHECK(summary.out.find("at each volume's size") == std::string::npos);
  }
  // Where the floors were usable too, each level's cost is also fitted within the bracket.
  if (calibrated.contains("overlapped") && calibrated["overlapped"].contains("fits")) {
    REQUIRE(calibrated.at("bounded").at("fits").size() == 2);
    for (const auto& [level, at] : calibrated["bounded"]["fits"][0].at("at").items())
      CHECK((at == "floor" || at == "between" || at == "dependent"));
    CHECK(verbose.out.find("within [floor, dependent]:") != std::string::npos);
    CHECK(summary.out.find("within [floor, dependent]:") == std::string::npos);
  }
  CHECK(q.at("context").at("counters").at("self_check").contains("ran"));
  const Args tiny = {"--scene",   "engine",  "--layout", "scanline,morton,hilbert",
                     "--filter",  "nearest", "--rays",   "straight,scatter",
                     "--cameras", "0",       "--image",  "6,6"};
  const auto t = run(Args{"run", "--sweep", "thesis"} + tiny + Args{"--out", thesis.string()});
  REQUIRE(t.status == 0);
  CHECK(t.out.find("scanline_2_3x") != std::string::npos);
  CHECK(schema_violation(thesis) == "");
  const auto tj = nlohmann::json::parse(slurp(thesis));
  CHECK(tj.at("thesis").at("rows").size() == 3 * 2 * 30);
  CHECK(tj.at("thesis").at("claims").size() == 9);
  REQUIRE(
      run(Args{"run", "--sweep", "thesis"} + tiny + Args{"--shard", "0/2", "--out", s0.string()}).status ==
      0);
  REQUIRE(
      run(Args{"run", "--sweep", "thesis"} + tiny + Args{"--shard", "1/2", "--out", s1.string()}).status ==
      0);
  const auto m = run({"merge", "--out", merged.string(), s0.string(), s1.string()});
  REQUIRE(m.status == 0);
  CHECK(m.out.find("merged 2 of 2 shards") != std::string::npos);
  CHECK(schema_violation(merged) == "");
  const auto mj = nlohmann::json::parse(slurp(merged));
  CHECK(mj.at("thesis").at("rows").size() == tj.at("thesis").at("rows").size());
  // The merged claims equal the unsharded run's, except index speed, which is timed.
  for (size_t i = 0; i + 1 < mj["thesis"]["claims"].size(); ++i)
    CHECK(mj["thesis"]["claims"][i]["holds"] == tj["thesis"]["claims"][i]["holds"]);
  // Pooled with a second run (the quick run's report again, an hour later and 10% slower): a report of
  // the schema, each time's runs both medians, and the spreads on the summary.
  auto later = q;
  later["context"]["date"] = "2030-01-01T00:00:00Z";
  for (auto& r : later["results"]) {
    for (auto& s : r["time"]["seconds"]) s = s.get<double>() * 1.1;
    for (const char* k : {"median_s", "min_s", "max_s"}) r["time"][k] = r["time"][k].get<double>() * 1.1;
  }
  for (const char* part : {"simulator", "renderer"})
    for (auto& row : later["speed_vs_error"][part]["rows"])
      row["seconds"] = row["seconds"].get<double>() * 1.1;
  const fs::path second = scratch() / "schema-quick-later.json", pooled = scratch() / "schema-pooled.json";
  write_file(second, later.dump());
  const auto pl = run({"pool", "--out", pooled.string(), quick.string(), second.string()});
  REQUIRE(pl.status == 0);
  CHECK(pl.out.find("pooled 2 runs of " + std::to_string(q["results"].size()) + " experiments") !=
        std::string::npos);
  CHECK(pl.out.find("within one run -> across 2 runs") != std::string::npos);
  CHECK(pl.out.find("  time ") != std::string::npos);
  CHECK(schema_violation(pooled) == "");
  const auto pj = nlohmann::json::parse(slurp(pooled));
  CHECK(pj.at("context").at("pooled").at("runs") == 2);
  CHECK(pj["results"][0]["time"]["runs"].size() == 2);
  CHECK(pj["results"][0]["time"]["max_s"].get<double>() ==
        Approx(q["results"][0]["time"]["max_s"].get<double>() * 1.1));
  // The speed against error study pooled too: each row's seconds the middle of the two runs'.
  CHECK(pj["context"]["pooled"]["speed_vs_error"] == "pooled");
  CHECK(pj["context"]["pooled"]["coherence"] == "the same in every run");
  const nlohmann::json& row = pj.at("speed_vs_error").at("renderer").at("rows").at(0);
  const double first_s = q["speed_vs_error"]["renderer"]["rows"][0]["seconds"];
  CHECK(row["runs"].size() == 2);
  CHECK(row["seconds"].get<double>() == Approx(first_s * 1.05));
  CHECK(pl.out.find("speed_vs_error, spread across the 2 runs") != std::string::npos);
  CHECK(pl.out.find("  renderer seconds ") != std::string::npos);
  // Bad usage (one report) exits 2, a bad report 1, each with one line; the pooled file is not written.
  auto bad_pool = run({"pool", "--out", (scratch() / "pool-one.json").string(), quick.string()});
  CHECK(bad_pool.status == 2);
  CHECK(lines(bad_pool.err) == 1);
  bad_pool =
      run({"pool", "--out", (scratch() / "pool-bad.json").string(), quick.string(), "/nonexistent.json"});
  CHECK(bad_pool.status == 1);
  CHECK(lines(bad_pool.err) == 1);
  CHECK(bad_pool.err.find("/nonexistent.json") != std::string::npos);
  CHECK_FALSE(fs::exists(scratch() / "pool-bad.json"));
  // The schema rejects what it must: a wrong schema string, a negative count, a missing reason.
  auto broken = q;
  broken["schema"] = "raycurve-report/2";
  write_file(scratch() / "broken1.json", broken.dump());
  CHECK_THAT(schema_violation(scratch() / "broken1.json"), Catch::Contains("schema"));
  broken = q;
  broken["results"][0]["samples"] = -1;
  write_file(scratch() / "broken2.json", broken.dump());
  CHECK_THAT(schema_violation(scratch() / "broken2.json"), Catch::Contains("results/0/samples"));
  // (measured is set to null first: where the machine has hardware counters it holds them, and the
  // reason is required only where it does not)
  broken = q;
  broken["results"][0]["measured"] = nullptr;
  broken["results"][0].erase("measured_reason");
  write_file(scratch() / "broken3.json", broken.dump());
  CHECK_THAT(schema_violation(scratch() / "broken3.json"), Catch::Contains("measured_reason"));
}

namespace {

// reports/plot.py, as users run it.
Result plot(const Args& args, const RunOptions& options = {}) {
  return run_program(Args{"/usr/bin/python3", std::string(RAYCURVE_TEST_DIR) + "/../reports/plot.py"} + args,
                     options);
}

// Width and height of a PNG file from its IHDR chunk, or {0, 0} when it is not one.
std::pair<uint32_t, uint32_t> png_size(const fs::path& p) {
  const std::string b = slurp(p);
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0)
    return {0, 0};
  const auto be32 = [&](size_t at) {
    return uint32_t(uint8_t(b[at])) << 24 | uint32_t(uint8_t(b[at + 1])) << 16 |
           uint32_t(uint8_t(b[at + 2])) << 8 | uint32_t(uint8_t(b[at + 3]));
  };
  return {be32(16), be32(20)};
}

}  // namespace

TEST_CASE("run --sweep thesis --study density: a report of every setting, its verdicts printed and drawn",
          "[cli][plot][study]") {
  const fs::path report = scratch() / "study.json", figures = scratch() / "study-figures";
  const auto r = run({"run",
                      "--sweep",
                      "thesis",
                      "--study",
                      "density",
                      "--scene",
                      "engine",
                      "--layout",
                      "scanline,morton,hilbert",
                      "--filter",
                      "nearest",
                      "--cameras",
                      "0",
                      "--spacings",
                      "48,24",
                      "--bend-degrees",
                      "0.5,4",
                      "--scatter-every",
                      "3",
                      "--spacing",
                      "24",
                      "--out",
                      report.string()});
  REQUIRE(r.status == 0);
  // One column per point of the study, one line per claim.
  CHECK_THAT(r.out,
             Catch::Contains("verdict at             s=48      s=24      bend=0.5  bend=4    k=3") &&
                 Catch::Contains("(s: ray spacing in voxels; bend: degrees per step, and k: steps between "
                                 "random turns, at s=24)"));
  CHECK(schema_violation(report) == "");
  const auto j = nlohmann::json::parse(slurp(report));
  const auto& study = j.at("thesis").at("study");
  CHECK(study.at("settings").size() == 4);
  CHECK(study.at("claims").size() == 9);
  for (const auto& c : j.at("thesis").at("claims")) {
    INFO(c.dump());
    CHECK(c.at("test").is_string());
    CHECK(c.contains("verdict"));
  }
  // A plain sweep reports its spacing and each scene's image.
  const fs::path plain = scratch() / "study-plain.json";
  REQUIRE(run({"run", "--sweep", "thesis", "--scene", "engine", "--layout", "morton,hilbert", "--filter",
               "nearest", "--rays", "straight", "--cameras", "0", "--spacing", "16", "--out", plain.string()})
              .status == 0);
  const auto p = nlohmann::json::parse(slurp(plain));
  CHECK(p["thesis"]["ray_spacing"] == 16.0);
  CHECK(p["thesis"]["images"]["engine"] == nlohmann::json::array({12, 12}));
  // --quick: 24x24 images, the spacing not stated.
  const fs::path quick = scratch() / "study-quick.json";
  REQUIRE(run({"run", "--sweep", "thesis", "--quick", "--scene", "engine", "--layout", "morton,hilbert",
               "--filter", "nearest", "--rays", "straight", "--cameras", "0", "--out", quick.string()})
              .status == 0);
  const auto q = nlohmann::json::parse(slurp(quick));
  CHECK(q["thesis"]["ray_spacing"].is_null());
  CHECK(q["thesis"]["images"]["engine"] == nlohmann::json::array({24, 24}));
  fs::remove_all(figures);
  const auto f = plot({"--out", figures.string(), report.string()});
  REQUIRE(f.status == 0);
  CHECK_THAT(f.out, Catch::Contains("thesis_study.png"));
  const auto [w, h] = png_size(figures / "thesis_study.png");
  CHECK(w > 400);
  CHECK(h > 300);
}

TEST_CASE(
    "reports/plot.py draws the figures of a run and a thesis sweep, exits 1 for bad input, 2 for bad usage",
    "[cli][plot]") {
  const fs::path quick = scratch() / "plot-quick.json", thesis = scratch() / "plot-thesis.json",
                 figures = scratch() / "figures";
  REQUIRE(run({"run", "--quick", "--out", quick.string()}).status == 0);
  REQUIRE(run({"run", "--sweep", "thesis", "--scene", "engine", "--layout", "scanline,hilbert", "--filter",
               "nearest", "--rays", "straight,scatter", "--cameras", "0", "--image", "6,6", "--out",
               thesis.string()})
              .status == 0);
  fs::remove_all(figures);
  const auto r = plot({"--out", figures.string(), thesis.string(), quick.string()});
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  // Every figure both reports make, each printed, each a PNG of a readable size; nothing else left behind.
  std::set<std::string> printed, made;
  std::istringstream lines_out(r.out);
  for (std::string l; std::getline(lines_out, l);) printed.insert(fs::path(l).filename().string());
  for (const auto& f : fs::directory_iterator(figures)) made.insert(f.path().filename().string());
  std::set<std::string> expected = {"thesis_fig3_1.png",  "thesis_fig3_3.png",         "thesis_fig3_4.png",
                                    "speed_vs_error.png", "simulated_vs_measured.png", "ns_per_sample.png"};
  // The calibrated cost model's figure, where this machine's chases gave usable miss costs.
  const bool calibrated = nlohmann::json::parse(slurp(quick))["cost_model"]["calibrated"].contains("fits");
  if (calibrated) expected.insert("cost_model.png");
  CHECK(printed == expected);
  CHECK(made == expected);
  for (const std::string& name : expected) {
    const auto [w, h] = png_size(figures / name);
    INFO(name);
    CHECK(w >= 400);
    CHECK(h >= 300);
  }
  // A run alone makes only its own figures.
  fs::remove_all(figures);
  const auto q = plot({quick.string(), "--out", figures.string()});
  CHECK(q.status == 0);
  CHECK(lines(q.out) == (calibrated ? 4 : 3));
  // A calibrated fit whose memory share passes 1 (a negative addressing cost, as noisy trilinear fits
  // give) still draws without a word on stderr: its labels stay inside the axes.
  if (calibrated) {
    nlohmann::json wide = nlohmann::json::parse(slurp(quick));
    for (auto& fit : wide["cost_model"]["calibrated"]["fits"])
      for (auto& [layout, cost] : fit["layouts"].items()) {
        cost["addressing_share"] = -1.3;
        cost["memory_share"] = 2.3;
      }
    const fs::path wide_report = scratch() / "plot-wide-share.json";
    write_file(wide_report, wide.dump());
    fs::remove_all(figures);
    const auto w = plot({wide_report.string(), "--out", figures.string()});
    CHECK(w.status == 0);
    CHECK(w.err.empty());
  }
  // With repetitions to compare: their figure too, with the round robin's pass factors.
  const fs::path repeated = scratch() / "plot-repeated.json";
  // (without the chases: no miss costs, which the figures of repetitions do not need)
  const auto repeated_run = run({"run", "--scene", "engine", "--layout", "scanline,hilbert", "--filter",
                                 "trilinear", "--rays", "straight", "--cameras", "0", "--image", "6,6",
                                 "--repetitions", "3", "--no-chases", "--out", repeated.string()});
  REQUIRE(repeated_run.status == 0);
  CHECK_THAT(repeated_run.out,
             Catch::Contains("calibrated cost model: none (no miss costs: skipped by --no-chases)"));
  CHECK(schema_violation(repeated) == "");
  fs::remove_all(figures);
  const auto rr = plot({repeated.string(), "--out", figures.string()});
  CHECK(rr.status == 0);
  CHECK_THAT(rr.out, Catch::Contains("repetitions.png"));
  const auto [rw, rh] = png_size(figures / "repetitions.png");
  CHECK(rw >= 400);
  CHECK(rh >= 300);
  // A pooled report: every run's repetitions one after another, each run's passes after the run before.
  auto again = nlohmann::json::parse(slurp(repeated));
  again["context"]["date"] = "2030-01-01T00:00:00Z";
  const fs::path second = scratch() / "plot-repeated-2.json", pooled = scratch() / "plot-pooled.json";
  write_file(second, again.dump());
  REQUIRE(run({"pool", "--out", pooled.string(), repeated.string(), second.string()}).status == 0);
  fs::remove_all(figures);
  const auto pr = plot({pooled.string(), "--out", figures.string()});
  CHECK(pr.status == 0);
  CHECK(pr.err.empty());
  CHECK_THAT(pr.out, Catch::Contains("repetitions.png") && Catch::Contains("speed_vs_error.png"));
  // Two runs: each one's figures named after its report, and the second against the first. Two files of
  // one name from different folders are told apart by their place on the command line.
  fs::remove_all(figures);
  const auto two = plot({"--out", figures.string(), repeated.string(), second.string()});
  CHECK(two.status == 0);
  CHECK(two.err.empty());
  std::set<std::string> both;
  for (const auto& f : fs::directory_iterator(figures)) both.insert(f.path().filename().string());
  for (const char* name : {"compare.png", "repetitions-plot-repeated.png", "repetitions-plot-repeated-2.png",
                           "ns_per_sample-plot-repeated.png", "ns_per_sample-plot-repeated-2.png",
                           "simulated_vs_measured-plot-repeated.png", "speed_vs_error-plot-repeated-2.png"}) {
    INFO(name);
    CHECK(both.count(name) == 1);
  }
  CHECK(both.count("repetitions.png") == 0);
  CHECK(lines(two.out) == both.size());
  const auto [cw, ch] = png_size(figures / "compare.png");
  CHECK(cw >= 400);
  CHECK(ch >= 300);
  // Cost models whose free fits priced each layout's samples: compare.png gains a panel of their ratios;
  // with calibrated fits too, one more.
  {
    const auto with_fit = [&](const fs::path& from, const fs::path& to, double hilbert_ns,
                              bool calibrated = false) {
      auto r = nlohmann::json::parse(slurp(from));
      const auto layout = [](double ns) {
        return nlohmann::json{{"ns_per_sample", ns},
                              {"ns_per_sample_se", 2.0},
                              {"addressing_share", 0.8},
                              {"memory_share", 0.2}};
      };
      r["cost_model"] = {{"model", "time_s = a[layout]*samples + b*L1_misses + c*L2_misses, per filter"},
                         {"misses", "simulated lru"}};
      r["cost_model"]["fits"] = {{{"filter", "trilinear"},
                                  {"observations", 12},
                                  {"fit",
                                   {{"ns_per_L1_miss", 3.0},
                                    {"ns_per_L2_miss", 20.0},
                                    {"r2", 0.99},
                                    {"degrees_of_freedom", 8},
                                    {"flags", nlohmann::json::array()}}},
                                  {"layouts", {{"scanline", layout(100)}, {"hilbert", layout(hilbert_ns)}}}}};
      if (calibrated)
        r["cost_model"]["calibrated"] = {
            {"model", "time_s = a[layout]*samples + misses at the chased latencies, per filter"},
            {"memory_share_is", "at most"},
            {"ns_per_miss", {{"L1", 2.0}, {"L2", 20.0}}},
            {"fits",
             {{{"filter", "trilinear"},
               {"observations", 12},
               {"r2", 0.9},
               {"flags", nlohmann::json::array()},
               {"layouts", {{"scanline", layout(90)}, {"hilbert", layout(hilbert_ns - 10)}}}}}}};
      write_file(to, r.dump());
    };
    const fs::path fa = scratch() / "plot-fit-a.json", fb = scratch() / "plot-fit-b.json";
    with_fit(repeated, fa, 150);
    with_fit(second, fb, 300);
    fs::remove_all(figures);
    const auto fitted = plot({"--out", figures.string(), fa.string(), fb.string()});
    CHECK(fitted.status == 0);
    CHECK(fitted.err.empty());
    const auto [fw, fh] = png_size(figures / "compare.png");
    CHECK(fw >= cw + 600);  // one more panel of 6.5 inches at 110 dpi
    CHECK(fh == ch);
    with_fit(repeated, fa, 150, true);
    with_fit(second, fb, 300, true);
    fs::remove_all(figures);
    const auto both_fits = plot({"--out", figures.string(), fa.string(), fb.string()});
    CHECK(both_fits.status == 0);
    CHECK(both_fits.err.empty());
    const auto [bw, bh] = png_size(figures / "compare.png");
    CHECK(bw >= fw + 600);
    CHECK(bh == ch);
  }
  const fs::path elsewhere = scratch() / "other";
  fs::create_directories(elsewhere);
  fs::copy_file(repeated, elsewhere / repeated.filename(), fs::copy_options::overwrite_existing);
  fs::remove_all(figures);
  const auto same_name =
      plot({"--out", figures.string(), repeated.string(), (elsewhere / repeated.filename()).string()});
  CHECK(same_name.status == 0);
  CHECK(fs::exists(figures / "ns_per_sample-1-plot-repeated.png"));
  CHECK(fs::exists(figures / "ns_per_sample-2-plot-repeated.png"));
  CHECK(fs::exists(figures / "compare.png"));

  // Bad input: exit 1, one line naming the file and what is wrong.
  const fs::path missing = scratch() / "no-such-report.json", array = scratch() / "array.json",
                 incomplete = scratch() / "incomplete.json";
  write_file(array, "[1, 2]");
  auto j = nlohmann::json::parse(slurp(quick));
  j["results"][0].erase("layout");
  write_file(incomplete, j.dump());
  for (const auto& [file, says] :
       std::vector<std::pair<fs::path, std::string>>{{missing, "cannot read the report"},
                                                     {array, "not a raycurve-report/1 report"},
                                                     {incomplete, "not a valid report"}}) {
    const auto b = plot({"--out", figures.string(), file.string()});
    INFO(file);
    CHECK(b.status == 1);
    CHECK(lines(b.err) == 1);
    CHECK_THAT(b.err, Catch::Contains(file.string()) && Catch::Contains(says));
  }
  CHECK_THAT(plot({incomplete.string()}).err, Catch::Contains("results/0") && Catch::Contains("layout"));
  // Without python3-jsonschema (an import that fails stands in for it) the same report still gets one
  // line, from what the figures could not find.
  const fs::path no_schema = scratch() / "no-jsonschema";
  fs::create_directories(no_schema);
  write_file(no_schema / "jsonschema.py", "raise ImportError('not installed')\n");
  const auto ns =
      plot({"--out", figures.string(), incomplete.string()}, {{"PYTHONPATH=" + no_schema.string()}});
  CHECK(ns.status == 1);
  CHECK(lines(ns.err) == 1);
  CHECK_THAT(ns.err, Catch::Contains("lack what the figures need") && Catch::Contains("layout"));

  // Bad usage: exit 2, one line; --help anywhere explains and exits 0.
  for (const Args& args :
       {Args{}, Args{"--out"}, Args{"--out", figures.string()}, Args{"--bogus", quick.string()}}) {
    const auto u = plot(args);
    INFO(args);
    CHECK(u.status == 2);
    CHECK(lines(u.err) == 1);
    CHECK(u.out.empty());
  }
  const auto h = plot({quick.string(), "--help"});
  CHECK(h.status == 0);
  CHECK_THAT(h.out, Catch::Contains("usage: reports/plot.py") && Catch::Contains("thesis_fig3_1.png"));
}

TEST_CASE("compare matches experiments and says by its status whether anything got worse", "[cli][compare]") {
  const fs::path a = scratch() / "cmp-a.json", b = scratch() / "cmp-b.json";
  REQUIRE(run({"run", "--quick", "--layout", "scanline,hilbert", "--out", a.string()}).status == 0);
  auto r = run({"compare", a.string(), a.string()});
  CHECK(r.status == 0);
  CHECK(r.out.find("8 matched: 0 slower") != std::string::npos);
  // The run's speed against error study, row by row: the same report moves nothing; one whose renderer
  // rows took twice as long says so there, and its status stays 0 (the study is shown, not counted).
  CHECK_THAT(r.out, Catch::Contains("speed against error (each run's speed_vs_error study") &&
                        Catch::Contains("simulator 1/1 ms") && Catch::Contains("speed-up") &&
                        Catch::Contains("rows moved beyond the noise and threshold; 0 with another error") &&
                        Catch::Contains("  0 of "));
  {
    const fs::path s = scratch() / "cmp-study.json";
    auto slow = nlohmann::json::parse(slurp(a));
    for (auto& row : slow["speed_vs_error"]["renderer"]["rows"])
      row["seconds"] = 2 * row["seconds"].get<double>();
    write_file(s, slow.dump());
    const auto st = run({"compare", a.string(), s.string()});
    CHECK(st.status == 0);
    CHECK_THAT(st.out, Catch::Contains("  renderer ") && Catch::Contains("  2.000       -") &&
                           Catch::Contains(" SLOWER\n") && Catch::Contains("8 matched: 0 slower"));
    const auto sj = nlohmann::json::parse(run({"compare", "--json", a.string(), s.string()}).out);
    CHECK(sj.at("speed_vs_error").at("renderer") == "compared");
    size_t moved = 0;
    for (const auto& row : sj["speed_vs_error"]["rows"])
      moved += row["part"] == "renderer" && row["moved"] == true && row["ratio"].get<double>() == Approx(2.0);
    CHECK(moved > 0);
    CHECK(moved == sj["speed_vs_error"]["rows"].size() - 4);  // every renderer row; the four simulator's not
  }
  // The two cost models, fit by fit: the quick run's two layouts are too few for the free fit, so the
  // calibrated fits are shown; one whose Hilbert samples cost twice as much says so, status still 0.
  CHECK_THAT(r.out, Catch::Contains("cost model (each run's cost_model") &&
                        Catch::Contains("A did not fit: no more results than coefficients") &&
                        Catch::Contains("calibrated, prices of a miss every filter's fit shares") &&
                        Catch::Contains("0 of 0 costs with standard errors"));
  {
    const fs::path s = scratch() / "cmp-cost.json";
    auto dear = nlohmann::json::parse(slurp(a));
    for (auto& f : dear["cost_model"]["calibrated"]["fits"]) {
      auto& h = f["layouts"]["hilbert"]["ns_per_sample"];
      h = 2 * h.get<double>();
    }
    write_file(s, dear.dump());
    const auto st = run({"compare", a.string(), s.string()});
    CHECK(st.status == 0);
    CHECK_THAT(st.out,
               Catch::Contains("    hilbert ns per sample") && Catch::Contains("    2.000  memory share"));
    const auto sj = nlohmann::json::parse(run({"compare", "--json", a.string(), s.string()}).out);
    CHECK(sj.at("cost_model").at("compared") == "compared");
    size_t doubled = 0, positive = 0;
    for (const auto& c : sj["cost_model"]["costs"])
      doubled +=
          c["model"] == "calibrated" && c["ratio"].is_number() && c["ratio"].get<double>() == Approx(2.0);
    // A ratio is given where A's cost is positive; a fit of a loaded machine's timings can price Hilbert's
    // samples at zero or below.
    for (const auto& f : dear["cost_model"]["calibrated"]["fits"])
      positive += f["layouts"]["hilbert"]["ns_per_sample"].get<double>() > 0;
    CHECK(positive > 0);
    CHECK(doubled == positive);
  }
  // Two thesis sweeps: matched row by row; one with a row of more misses is worse (exit 3), one with
  // other settings (denser rays) is not counted.
  {
    const fs::path ta = scratch() / "cmp-thesis-a.json", tb = scratch() / "cmp-thesis-b.json";
    REQUIRE(run({"run", "--sweep", "thesis", "--scene", "engine", "--layout", "scanline,hilbert", "--filter",
                 "nearest", "--rays", "straight", "--cameras", "0", "--image", "6,6", "--out", ta.string()})
                .status == 0);
    const auto same = run({"compare", ta.string(), ta.string()});
    CHECK(same.status == 0);
    CHECK_THAT(same.out, Catch::Contains("thesis sweeps (run --sweep thesis): 60 rows matched") &&
                             Catch::Contains("  scanline     1.000") &&
                             Catch::Contains("the thesis's claims:") &&
                             Catch::Contains("0 rows with more misses, 0 with fewer"));
    CHECK(same.out.find("CHANGED") == std::string::npos);
    CHECK(same.out.find("experiment ") == std::string::npos);  // no experiments: no table for them
    auto t = nlohmann::json::parse(slurp(ta));
    auto& row = t["thesis"]["rows"][0];
    row["misses"] = 3 * row["misses"].get<uint64_t>() + 3;
    row["misses_per_filter_application"] =
        row["misses"].get<double>() / row["filter_applications"].get<double>();
    write_file(tb, t.dump());
    const auto worse = run({"compare", ta.string(), tb.string()});
    CHECK(worse.status == 3);
    CHECK_THAT(worse.out,
               Catch::Contains("  changed: engine scanline nearest straight 1K 1-way 16B") &&
                   Catch::Contains("1 rows with more misses, 0 with fewer (beyond the threshold): MORE "
                                   "MISSES, counted as worse"));
    t["thesis"]["image"] = {12, 12};
    write_file(tb, t.dump());
    const auto other = run({"compare", "--json", ta.string(), tb.string()});
    CHECK(other.status == 0);
    const auto oj = nlohmann::json::parse(other.out);
    CHECK(oj["thesis"]["settings_differ"][0]["field"] == "thesis.image");
    CHECK(oj["thesis"]["more_misses"] == 1);
    CHECK(oj["thesis"]["worse"] == false);
  }
  // B: every experiment twice as slow and with more L1 misses.
  auto j = nlohmann::json::parse(slurp(a));
  for (auto& e : j["results"]) {
    for (const char* k : {"median_s", "min_s", "max_s"}) e["time"][k] = 2 * e["time"][k].get<double>();
    e["simulated"]["lru"]["L1"]["misses"] = e["simulated"]["lru"]["L1"]["misses"].get<uint64_t>() * 2;
  }
  write_file(b, j.dump());
  r = run({"compare", a.string(), b.string()});
  CHECK(r.status == 3);
  CHECK(r.out.find("8 slower") != std::string::npos);
  CHECK(r.out.find("MORE MISSES") != std::string::npos);
  CHECK(r.out.find("DIFFERS") == std::string::npos);  // the same chases in both
  // Hardware counts (given to both, so that this runs with a PMU or without): B's L1 demand misses three
  // times A's are shown beside the simulated ones and summed up, and do not make the status worse.
  {
    const fs::path ma = scratch() / "cmp-ma.json", mb = scratch() / "cmp-mb.json";
    auto with_counts = [&](double l1) {
      auto report = nlohmann::json::parse(slurp(a));
      for (auto& e : report["results"])
        e["measured"] = {{"l1d_demand_misses", {{"value", l1}, {"min", l1}, {"max", l1}}},
                         {"l2_demand_misses", {{"value", 50.0}, {"min", 50.0}, {"max", 50.0}}}};
      return report;
    };
    write_file(ma, with_counts(100).dump());
    write_file(mb, with_counts(300).dump());
    const auto m = run({"compare", ma.string(), mb.string()});
    CHECK(m.status == 0);
    CHECK(m.out.find("measured L1 3.000*  measured L2 1.000  ") != std::string::npos);
    CHECK(m.out.find("8 with a hardware count moved beyond its noise (*)") != std::string::npos);
  }
  r = run({"compare", "--json", a.string(), b.string()});
  CHECK(r.status == 3);
  CHECK(nlohmann::json::parse(r.out).at("worse") == true);
  CHECK(nlohmann::json::parse(r.out).at("memory_differs") == false);
  // B's memory four times as slow past the last level at its volume's size: the rows on that volume
  // are marked, and the summary says how many of the slower ones it covers. A's own chases before and
  // after its experiments can differ on a busy machine, so both reports get A's chase after the run
  // alone (B's four times as slow), which leaves one reading of each size.
  const fs::path a1 = scratch() / "cmp-a1.json";
  auto one_reading = [](nlohmann::json report, double factor) {
    auto& costs = report["context"]["miss_costs"];
    for (auto& d : costs["last_level_by_data"]) {
      d["chase"]["ns_per_load"] = factor * d["chase"]["ns_per_load"].get<double>();
      d["before"] = d["chase"];
    }
    costs["beyond"] = costs["last_level_by_data"].back()["chase"];
    return report;
  };
  write_file(a1, one_reading(nlohmann::json::parse(slurp(a)), 1).dump());
  write_file(b, one_reading(j, 4).dump());
  const Args pair = {a1.string(), b.string()};
  r = run(Args{"compare"} + pair);
  CHECK(r.status == 3);
  CHECK(r.out.find("DIFFERS") != std::string::npos);
  CHECK(r.out.find("MEMORY 4.00x") != std::string::npos);
  CHECK(r.out.find("8 of the 8 slower or faster are on volumes whose memory latency differed") !=
        std::string::npos);
  // Both runs took a pause test at the volume's size: each says what it found.
  CHECK((r.out.find("  pause test: A held") != std::string::npos ||
         r.out.find("  pause test: A LOST IN TIME") != std::string::npos ||
         r.out.find("  pause test: A not judged") != std::string::npos));
  CHECK(r.out.find(", B ") != std::string::npos);
  const auto jm = nlohmann::json::parse(run(Args{"compare", "--json"} + pair).out);
  CHECK(jm.at("memory_differs") == true);
  CHECK(jm.at("rows").at(0).at("memory_ratio").get<double>() == Approx(4.0));
  // Bad input and usage.
  r = run({"compare", a.string(), "/nonexistent.json"});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("/nonexistent.json") != std::string::npos);
  for (const char* bad : {"compare", "compare --threshold x A B", "merge", "pool", "run --sweep nope"}) {
    r = run(words(bad));
    INFO(bad << " -> " << r.err);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
  }
  r = run({"compare", "--threshold", "nan", a.string(), a.string()});
  CHECK(r.status == 2);
}

TEST_CASE("run --volume runs a user's file as a scene, a bad file exits 1 naming it", "[cli]") {
  const fs::path out = scratch() / "volume-run.json";
  const std::string brain = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
  auto r = run({"run", "--quick", "--no-chases", "--layout", "scanline,morton", "--volume", brain, "--out",
                out.string()});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(slurp(out));
  REQUIRE(j.at("results").size() == 2 * 2 * 2);
  for (const auto& e : j["results"]) CHECK(e.at("scene") == brain);
  CHECK(j.at("coherence").at(0).at("dims") == nlohmann::json::array({128, 128, 84}));
  write_file(scratch() / "broken.nrrd", "NRRD0004\ntype: float\n");
  r = run({"run", "--quick", "--volume", (scratch() / "broken.nrrd").string(), "--out", out.string()});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("broken.nrrd") != std::string::npos);
  CHECK(nlohmann::json::parse(slurp(out)).at("results").size() == 8);  // the previous report is intact
}

TEST_CASE("run --shard splits the experiments, bad filters exit 2", "[cli]") {
  const fs::path a = scratch() / "shard0.json", b = scratch() / "shard1.json";
  REQUIRE(run({"run", "--quick", "--no-chases", "--shard", "0/2", "--out", a.string()}).status == 0);
  const auto r1 = run({"run", "--quick", "--no-chases", "--shard", "1/2", "--out", b.string()});
  REQUIRE(r1.status == 0);
  const auto ja = nlohmann::json::parse(slurp(a)), jb = nlohmann::json::parse(slurp(b));
  CHECK(ja.at("results").size() == 8);
  CHECK(jb.at("results").size() == 8);
  // The whole-run studies run in shard 0 only, and shard 1 says so; the merge takes shard 0's.
  CHECK(ja["context"]["suite"]["whole_run_studies"] == true);
  CHECK(ja["speed_vs_error"].is_object());
  CHECK(!ja["coherence"].empty());
  CHECK(jb["context"]["suite"]["whole_run_studies"] == false);
  CHECK(jb["speed_vs_error"].is_null());
  CHECK(jb["coherence"].empty());
  CHECK(r1.out.find("left to shard 0/2") != std::string::npos);
  const fs::path m = scratch() / "shards-merged.json", m1 = scratch() / "shard1-merged.json";
  REQUIRE(run({"merge", "--out", m.string(), b.string(), a.string()}).status == 0);
  const auto jm = nlohmann::json::parse(slurp(m));
  CHECK(jm["speed_vs_error"] == ja["speed_vs_error"]);
  CHECK(jm["coherence"] == ja["coherence"]);
  CHECK(jm["context"]["suite"]["whole_run_studies"] == true);
  REQUIRE(run({"merge", "--out", m1.string(), b.string()}).status == 0);
  const auto jm1 = nlohmann::json::parse(slurp(m1));
  CHECK(jm1["partial"] == true);
  CHECK(jm1["speed_vs_error"].is_null());
  CHECK(jm1["context"]["suite"]["whole_run_studies"] == false);
  for (const char* bad :
       {"run --shard 2/2", "run --shard x", "run --scene teapot", "run --filter sharp", "run --rays zigzag",
        "run --cameras 17", "run --repetitions 0", "run --cache L2=3K:7:64"}) {
    const auto r = run(words(bad));
    INFO(bad << " -> " << r.err);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
  }
}

TEST_CASE("run that cannot write its report exits 1 and keeps the old one", "[cli]") {
  const fs::path dir = scratch() / "blocked";
  fs::create_directories(dir);
  const fs::path file = dir / "plain-file";
  write_file(file, "keep");
  const auto r = run({"run", "--quick", "--no-chases", "--quiet", "--out", (file / "report.json").string()});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("plain-file") != std::string::npos);
  CHECK(slurp(file) == "keep");
  // Found before the run: nothing ran (no progress, no summary), for the thesis sweep too.
  for (const Args& what :
       {Args{"run", "--quick", "--no-chases"}, Args{"run", "--sweep", "thesis", "--quick"}}) {
    const auto p = run(what + Args{"--out", (file / "report.json").string()});
    CHECK(p.status == 1);
    CHECK(lines(p.err) == 1);
    CHECK(p.err.starts_with("raycurve: "));
    CHECK(p.out.empty());
  }
}

namespace {}  // namespace

TEST_CASE("simulate reads din, prints a table or one JSON object", "[cli][simulate]") {
  const fs::path trace = scratch_file("t.din",
                                      "# two reads of one line, a write, an instruction fetch\n"
                                      "r 0 4\nr 8 4\nw 1000 4\ni 400 4\n0 2000\n1 40\n");
  auto r =
      run({"simulate", "--trace", trace.string(), "--cache", "L1=1K:2:64", "--cache", "L2=8K:4:64:plru"});
  REQUIRE(r.status == 0);
  CHECK(r.out.find("L2=8K:4:64:plru") != std::string::npos);
  CHECK(r.out.find("1 instruction fetches skipped") != std::string::npos);
  r = run({"simulate", "--trace", trace.string(), "--cache", "L1=1K:2:64", "--cache", "L2=8K:4:64",
           "--classify", "--json"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("trace_accesses") == 5);
  CHECK(j.at("instruction_fetches_skipped") == 1);
  CHECK(j.at("simulate_seconds").get<double>() >= 0);
  // The sweep's replay counts them as the hierarchy's does.
  r = run({"simulate", "--trace", trace.string(), "--sweep", "sizes=1K..2K,ways=1,2,line=64", "--json"});
  REQUIRE(r.status == 0);
  const auto sj = nlohmann::json::parse(r.out);
  CHECK(sj.at("trace_accesses") == 5);
  CHECK(sj.at("instruction_fetches_skipped") == 1);
  CHECK(j.at("read_seconds").get<double>() >= 0);
  // The trace is read on a thread of its own; the whole takes at least the simulating.
  CHECK(j.at("elapsed_seconds").get<double>() >= j.at("simulate_seconds").get<double>());
  CHECK(sj.at("elapsed_seconds").get<double>() >= 0);
  REQUIRE(j.at("levels").size() == 2);
  const auto& l1 = j.at("levels")[0];
  CHECK(l1.at("name") == "L1");
  CHECK(l1.at("accesses") == 5);
  CHECK(l1.at("misses") == 4);
  CHECK(l1.at("hits") == 1);
  CHECK(l1.at("compulsory") == 4);
  CHECK(j.at("levels")[1].at("accesses") == 4);
}

TEST_CASE("simulate --seed picks random replacement's sequence, reproducibly", "[cli][simulate]") {
  // Six lines cycling through one 4-way set (1K apart: 16 sets of 64 bytes): random replacement's victims
  // decide every count.
  std::ostringstream text;
  for (int pass = 0; pass < 20; ++pass)
    for (int line = 0; line < 6; ++line) text << "r " << std::hex << line * 1024 << " 4\n";
  const fs::path trace = scratch_file("random.din", text.str());
  const auto misses = [&](const Args& seed) {
    const auto r =
        run(Args{"simulate", "--trace", trace.string(), "--cache", "L1=4K:4:64:random", "--json"} + seed);
    REQUIRE(r.status == 0);
    return nlohmann::json::parse(r.out).at("levels")[0].at("misses").get<uint64_t>();
  };
  std::set<uint64_t> seen;
  for (int seed = 1; seed <= 8; ++seed) {
    const uint64_t m = misses({"--seed", std::to_string(seed)});
    CHECK(m == misses({"--seed", std::to_string(seed)}));  // the same seed, the same counts
    CHECK(m >= 6);
    CHECK(m <= 120);
    seen.insert(m);
  }
  CHECK(seen.size() > 1);                        // the seed changes the sequence
  CHECK(misses({}) == misses({"--seed", "1"}));  // the default seed is 1
}

TEST_CASE("simulate sweeps in one pass and samples with its error", "[cli][simulate]") {
  std::string text;
  for (int i = 0; i < 4000; ++i) text += "r " + std::to_string(100000 + (i * 37) % 5000 * 16) + " 4\n";
  const fs::path trace = scratch_file("s.din", text);
  auto r = run({"simulate", "--trace", trace.string(), "--sweep", "sizes=1K..8K,ways=1,2,line=16", "--json"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("results").size() == 4 * 2);
  for (const auto& row : j.at("results")) CHECK(row.at("accesses") == 4000);
  r = run({"simulate", "--trace", trace.string(), "--cache", "L1=4K:4:16", "--sample-sets", "1/4", "--json"});
  REQUIRE(r.status == 0);
  const auto s = nlohmann::json::parse(r.out);
  CHECK(s.at("sampling").at("fraction") == "1/4");
  CHECK(s.at("sampling").at("levels")[0].contains("relative_error"));
  CHECK(s.at("sampling").contains("speedup"));
  // 4000 accesses take microseconds: the summary gives no speed-up for them, only the error.
  r = run({"simulate", "--trace", trace.string(), "--cache", "L1=4K:4:16", "--sample-sets", "1/4"});
  REQUIRE(r.status == 0);
  CHECK(r.out.find("too short to time a speed-up; error of the miss estimate: L1 ") != std::string::npos);
  CHECK(r.out.find("faster than the full run") == std::string::npos);
}

TEST_CASE("simulate refuses bad traces with the file and line, exit 1", "[cli][simulate]") {
  const fs::path bad = scratch_file("bad.din", "r 0 4\nr 0 0\n");
  auto r = run({"simulate", "--trace", bad.string(), "--cache", "L1=1K:2:64"});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("bad.din:2: size 0") != std::string::npos);
  r = run({"simulate", "--trace", (scratch() / "missing.din").string(), "--cache", "L1=1K:2:64"});
  CHECK(r.status == 1);
  CHECK(r.err.find("missing.din") != std::string::npos);
  const fs::path bin = scratch_file("bad.bin", std::string("RCTRACE\x01\x00", 9));
  r = run({"simulate", "--trace", bin.string(), "--cache", "L1=1K:2:64"});
  CHECK(r.status == 1);
  CHECK(r.err.find("truncated") != std::string::npos);
}

TEST_CASE("simulate without --cache models this machine's caches, as with their specs given",
          "[cli][simulate]") {
  std::string text;
  for (int i = 0; i < 20000; ++i) text += "r " + std::to_string(100000 + (i * 7919) % 40000 * 64) + " 4\n";
  const fs::path trace = scratch_file("machine.din", text);
  const auto r = run({"simulate", "--trace", trace.string(), "--policy", "plru", "--json"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("hierarchy") == "this machine (hwloc)");
  CHECK(j.at("hierarchy_notes").is_array());
  REQUIRE_FALSE(j.at("levels").empty());
  Args caches;
  for (const auto& l : j.at("levels")) {
    CHECK(l.at("policy") == "plru");
    caches += {"--cache", l.at("spec").get<std::string>()};
  }
  CHECK(j.at("levels")[0].at("name") == "L1");
  const auto given = run(Args{"simulate", "--trace", trace.string()} + caches + Args{"--json"});
  REQUIRE(given.status == 0);
  const auto g = nlohmann::json::parse(given.out);
  CHECK(g.at("hierarchy") == "--cache");
  CHECK(g.at("levels") == j.at("levels"));
  const auto table = run({"simulate", "--trace", trace.string()});
  REQUIRE(table.status == 0);
  CHECK(table.out.find("this machine's caches as hwloc reports them") != std::string::npos);
}

TEST_CASE("simulate reads standard input and compressed traces as it reads files", "[cli][simulate]") {
  std::string text;
  for (int i = 0; i < 30000; ++i)
    text += (i % 7 ? "r " : "w ") + std::to_string(4096 + (i * 53) % 9000 * 8) + " 8\n";
  const fs::path trace = scratch_file("plain.din", text);
  const Args cache = words("--cache L1=4K:4:64 --cache L2=32K:8:64 --json");
  const auto file = run(Args{"simulate", "--trace", trace.string()} + cache);
  REQUIRE(file.status == 0);
  const auto expected = nlohmann::json::parse(file.out).at("levels");
  const auto piped = run(Args{"simulate", "--trace", "-"} + cache, {{}, trace.string()});
  REQUIRE(piped.status == 0);
  CHECK(nlohmann::json::parse(piped.out).at("levels") == expected);
  CHECK(nlohmann::json::parse(piped.out).at("trace") == "-");
  // gzip through the gzip tool when it is there (Debian's is essential), and its output on stdin too.
  if (const Result gzip = run_program({"gzip", "-c", trace.string()}); gzip.status == 0) {
    write_file(scratch() / "plain.din.gz", gzip.out);
    const auto gz = run(Args{"simulate", "--trace", (scratch() / "plain.din.gz").string()} + cache);
    REQUIRE(gz.status == 0);
    CHECK(nlohmann::json::parse(gz.out).at("levels") == expected);
    const auto gz_piped =
        run(Args{"simulate", "--trace", "-"} + cache, {{}, (scratch() / "plain.din.gz").string()});
    REQUIRE(gz_piped.status == 0);
    CHECK(nlohmann::json::parse(gz_piped.out).at("levels") == expected);
  }
  const fs::path bad = scratch_file("bad-stdin.din", "r 0 4\nq 1 2\n");
  const auto r = run({"simulate", "--trace", "-", "--cache", "L1=1K:2:64"}, {{}, bad.string()});
  CHECK(r.status == 1);
  CHECK(r.err ==
        "raycurve: standard input:2: unknown access type 'q' (expected r, w, i, m, c or v followed by "
        "HEXADDR HEXSIZE, or a label 0..5 followed by HEXADDR)\n");
}

namespace {

// valgrind lackey's lines as extended din: L r, S w, M r then w, I i, the decimal size in hex.
std::string lackey_as_din(const std::string& lackey) {
  std::istringstream in(lackey);
  std::string line, out;
  while (std::getline(in, line)) {
    if (line.size() < 4 || line[0] == '=') continue;
    const char kind = line[0] == 'I' ? 'I' : line[1];
    const size_t comma = line.find(',');
    const std::string address = line.substr(3, comma - 3);
    char size[16];
    std::snprintf(size, sizeof size, "%x", std::stoi(line.substr(comma + 1)));
    const std::string rest = " " + address + " " + size + "\n";
    if (kind == 'I') out += "i" + rest;
    if (kind == 'L' || kind == 'M') out += "r" + rest;
    if (kind == 'S' || kind == 'M') out += "w" + rest;
  }
  return out;
}

}  // namespace

TEST_CASE("simulate reads valgrind lackey's output, from a pipe too, as the same accesses in din",
          "[cli][simulate]") {
  // A real program's lackey trace where valgrind is installed; a recorded excerpt otherwise.
  const fs::path lackey = scratch() / "true.lackey";
  const Result lackey_run = run_program({"valgrind", "--tool=lackey", "--trace-mem=yes", "true"});
  const bool traced = lackey_run.status == 0;
  if (traced)
    write_file(lackey, lackey_run.err);
  else
    scratch_file("true.lackey",
                 "==7== Lackey, an example Valgrind tool\n==7== Command: true\n==7== \nI  0401ab70,3\n"
                 " S 1fff0005a8,8\n L 04227d8,8\n M 0422a40,4\nI  0401ab73,5\n==7== \n==7== Exit code: 0\n");
  const std::string text = slurp(lackey);
  const fs::path din = scratch_file("true.din", lackey_as_din(text));
  const Args cache = words("--cache L1=4K:4:64 --cache L2=32K:8:64 --json");
  const auto piped =
      run(Args{"simulate", "--trace-format", "lackey", "--trace", "-"} + cache, {{}, lackey.string()});
  REQUIRE(piped.status == 0);
  const auto j = nlohmann::json::parse(piped.out);
  const auto as_din = run(Args{"simulate", "--trace", din.string()} + cache);
  REQUIRE(as_din.status == 0);
  const auto d = nlohmann::json::parse(as_din.out);
  CHECK(j.at("format") == "lackey");
  CHECK(d.at("format") == "din");
  CHECK(j.at("levels") == d.at("levels"));
  CHECK(j.at("trace_accesses") == d.at("trace_accesses"));
  CHECK(j.at("instruction_fetches_skipped") == d.at("instruction_fetches_skipped"));
  CHECK(j.at("valgrind_lines_skipped").get<uint64_t>() >= 4);
  if (traced) CHECK(j.at("trace_accesses").get<uint64_t>() > 10000);
  // Detected from the first line, without --trace-format; and the table says what was skipped.
  const auto detected = run({"simulate", "--trace", lackey.string(), "--cache", "L1=4K:4:64"});
  REQUIRE(detected.status == 0);
  CHECK(detected.out.find("data accesses (lackey; ") != std::string::npos);
  CHECK(detected.out.find(" of valgrind's own lines skipped") != std::string::npos);
  // A program's own line among lackey's, and a din line in a lackey trace: the line, what was expected.
  const fs::path mixed = scratch_file("mixed.lackey", "==7== Lackey\n L 10,4\nhello\n");
  const auto m =
      run({"simulate", "--trace-format", "lackey", "--trace", mixed.string(), "--cache", "L1=1K:2:64"});
  CHECK(m.status == 1);
  CHECK(m.err ==
        "raycurve: " + mixed.string() +
            ":3: 'hello': expected valgrind lackey's 'I  HEXADDR,SIZE', ' L|S|M HEXADDR,SIZE' or one of "
            "valgrind's '==PID==' lines\n");
  const fs::path din_in_lackey = scratch_file("din-in.lackey", " L 10,4\nr 20 4\n");
  // --format, the older name of --trace-format, still works.
  const auto dl = run({"simulate", "--trace", "-", "--format", "lackey", "--cache", "L1=1K:2:64"},
                      {{}, din_in_lackey.string()});
  CHECK(dl.status == 1);
  CHECK(dl.err.find("standard input:2: 'r 20 4': expected valgrind lackey's") != std::string::npos);
  CHECK(dl.err.find("(this line is din: --trace-format din)") != std::string::npos);
  const fs::path truncated = scratch_file("truncated.lackey", " L 10,4\n S 20,");
  const auto t = run({"simulate", "--trace", truncated.string(), "--cache", "L1=1K:2:64"});
  CHECK(t.status == 1);
  CHECK(t.err == "raycurve: " + truncated.string() + ":2: size '' is not a decimal number\n");
  const auto f =
      run({"simulate", "--trace", truncated.string(), "--trace-format", "pin", "--cache", "L1=1K:2:64"});
  CHECK(f.status == 2);
  CHECK(f.err.find("--trace-format: 'pin' (expected din, lackey or bin)") != std::string::npos);
}

namespace {
std::string hex(uint64_t v) {
  char s[24];
  std::snprintf(s, sizeof s, "%llx", static_cast<unsigned long long>(v));
  return s;
}
}  // namespace

TEST_CASE("simulate --skip warms the caches uncounted, --limit stops, both say where the trace ends",
          "[cli][simulate]") {
  // 64 lines read twice over, 8 reads per line: a 4K cache holds them all.
  std::string text;
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < 512; ++i) text += "r " + hex(0x10000 + i * 8) + " 8\ni 400 4\n";
  const fs::path trace = scratch_file("twice.din", text);
  const Args cache = words("--cache L1=4K:4:64 --classify --json");
  const auto all = nlohmann::json::parse(run(Args{"simulate", "--trace", trace.string()} + cache).out);
  CHECK(all.at("levels")[0].at("misses") == 64);
  const auto warm = run(Args{"simulate", "--trace", trace.string(), "--skip", "512"} + cache);
  REQUIRE(warm.status == 0);
  const auto w = nlohmann::json::parse(warm.out);
  CHECK(w.at("warm_up_accesses") == 512);
  CHECK(w.at("trace_accesses") == 512);
  CHECK(w.at("instruction_fetches_skipped") == 513);  // those after the warm-up's last data access
  CHECK(w.at("levels")[0].at("accesses") == 512);
  CHECK(w.at("levels")[0].at("misses") == 0);      // warm: every line held
  CHECK(w.at("levels")[0].at("compulsory") == 0);  // and seen before
  // --limit N counts as a trace of its first N data accesses does.
  std::string first;
  for (int i = 0; i < 100; ++i) first += "r " + hex(0x10000 + i * 8) + " 8\ni 400 4\n";
  const auto cut = nlohmann::json::parse(
      run(Args{"simulate", "--trace", scratch_file("first.din", first).string()} + cache).out);
  const auto limited = run(Args{"simulate", "--trace", trace.string(), "--limit", "100"} + cache);
  REQUIRE(limited.status == 0);
  const auto l = nlohmann::json::parse(limited.out);
  CHECK(l.at("levels") == cut.at("levels"));
  CHECK(l.at("trace_accesses") == 100);
  CHECK(l.at("limit") == 100);
  const auto both = nlohmann::json::parse(
      run(Args{"simulate", "--trace", trace.string(), "--skip", "512", "--limit", "1"} + cache).out);
  CHECK(both.at("levels")[0].at("accesses") == 1);
  CHECK(both.at("levels")[0].at("misses") == 0);
  // The same over a pipe and for the sweep.
  const auto sweep =
      run({"simulate", "--trace", "-", "--skip", "512", "--sweep", "sizes=1K..4K,ways=4,line=64", "--json"},
          {{}, trace.string()});
  REQUIRE(sweep.status == 0);
  CHECK(nlohmann::json::parse(sweep.out).at("results")[2].at("misses") == 0);
  CHECK(nlohmann::json::parse(sweep.out).at("results")[2].at("accesses") == 512);
  // Beyond the trace: how many data accesses it holds.
  const auto past = run(Args{"simulate", "--trace", trace.string(), "--skip", "1024"} + cache);
  CHECK(past.status == 1);
  CHECK(past.err == "raycurve: " + trace.string() +
                        ": --skip 1024 leaves nothing to count: the trace holds 1024 data accesses\n");
  CHECK(run(Args{"simulate", "--trace", trace.string(), "--skip", "5000"} + cache)
            .err.find("holds 1024 data accesses") != std::string::npos);
  const auto over =
      run(Args{"simulate", "--trace", trace.string(), "--skip", "24", "--limit", "1001"} + cache);
  CHECK(over.status == 1);
  CHECK(
      over.err ==
      "raycurve: " + trace.string() +
          ": --limit 1001 reaches past the trace, which holds 1024 data accesses (24 of them the warm-up)\n");
  for (const char* bad : {" --limit 0", " --skip x", " --limit -1"}) {
    INFO(bad);
    const auto u = run(Args{"simulate", "--trace", trace.string()} + words(bad) + cache);
    CHECK(u.status == 2);
  }
}

TEST_CASE("simulate applies DineroIV's copy-back and invalidate records, a sweep refuses them",
          "[cli][simulate]") {
  const fs::path trace = scratch_file("control.din", "w 1000 8\nc 1000 1\nR 1000 4\nv 0 0\nr 1000 4\n");
  const auto r = run(
      {"simulate", "--trace", trace.string(), "--cache", "L1=1K:2:64", "--cache", "L2=4K:4:64", "--json"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j.at("trace_accesses") == 3);
  CHECK(j.at("copy_back_and_invalidate_records") == 2);
  CHECK(j.at("levels")[0].at("misses") == 2);
  CHECK(j.at("levels")[0].at("writebacks") == 1);
  CHECK(j.at("levels")[0].at("invalidations") == 1);
  CHECK(j.at("levels")[1].at("invalidations") == 1);
  const auto s = run({"simulate", "--trace", trace.string(), "--sweep", "sizes=1K,ways=2,line=64"});
  CHECK(s.status == 1);
  CHECK(s.err.find("copy-back records (DineroIV's c) need a simulator that holds lines") !=
        std::string::npos);
}

TEST_CASE("probe reports caches, counters with their reason, software counters and protocol facts",
          "[cli][probe]") {
  const auto r = run({"probe", "--json"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j.at("caches").is_array());
  REQUIRE_FALSE(j.at("caches").empty());
  for (const auto& c : j.at("caches")) {
    CHECK(c.at("size").get<uint64_t>() > 0);
    CHECK((c.at("type") == "data" || c.at("type") == "unified" || c.at("type") == "instruction"));
    CHECK(c.contains("inclusive"));
    CHECK(c.at("source") == "hwloc");
  }
  const auto& counters = j.at("counters");
  CHECK(counters.at("available").is_boolean());
  if (!counters.at("available").get<bool>()) CHECK_FALSE(counters.at("reason").get<std::string>().empty());
  CHECK(counters.at("software").at("ok") == true);
  // What reading a group costs: the software group by read() only (rdpmc never serves software events),
  // the hardware group where there is one, else its reason.
  const auto& cost = counters.at("read_cost");
  CHECK(cost.at("software").at("read_us").get<double>() > 0);
  CHECK(cost["software"].at("user_us").is_null());
  CHECK(cost["software"].at("events") == counters["software"]["events"].size());
  if (cost.at("hardware").contains("read_us"))
    CHECK(cost["hardware"]["read_us"].get<double>() > 0);
  else
    CHECK_FALSE(cost["hardware"].at("reason").get<std::string>().empty());
  if (!counters["available"].get<bool>()) CHECK(cost["hardware"].contains("reason"));
  CHECK(counters.at("software").at("events").at("task-clock").at("value").get<uint64_t>() > 0);
  CHECK(j.at("protocol").at("pinned_cpu").get<int>() >= 0);
  const std::string aslr = j["protocol"].at("address_randomization");
  CHECK((aslr.starts_with("on (randomize_va_space ") || aslr == "off (randomize_va_space 0)" ||
         aslr == "off for this process (ADDR_NO_RANDOMIZE)" || aslr == "unknown"));
  CHECK_FALSE(j.at("simulated").at("levels").empty());
  // One chase inside each simulated level, one past the last, slower than the first.
  const auto& costs = j.at("miss_costs");
  REQUIRE(costs.at("levels").size() == j.at("simulated").at("levels").size());
  CHECK(costs.at("beyond").at("ns_per_load").get<double>() >
        costs.at("levels")[0].at("chase").at("ns_per_load").get<double>());
  const std::string text = run({"probe"}).out;
  CHECK(text.find("hardware counters:") != std::string::npos);
  CHECK(text.find("\n  address randomization ") != std::string::npos);
  CHECK(text.find("\nreading a counter group: software (") != std::string::npos);
  CHECK(text.find("load latency (pointer chases over") != std::string::npos);
  // Past the last level, the overlapped floor with its chains, in the JSON and in the text.
  const auto& floor = costs.at("beyond").at("overlapped");
  CHECK(floor.at("chains").get<int>() >= 2);
  CHECK(floor.at("ns_per_load").get<double>() >
        0);  // (below one chain's on a quiet machine; timing, not code)
  CHECK(text.find(" chains)") != std::string::npos);
  // The pause test at the size of the chase past the last level, its five pauses, judged.
  REQUIRE(j.at("pause_tests").size() == 1);
  const auto& paused = j["pause_tests"][0];
  CHECK(paused.at("bytes") == costs["beyond"]["bytes"]);
  REQUIRE(paused.at("readings").size() == 5);
  for (size_t i = 1; i < 5; ++i)
    CHECK(paused["readings"][i].at("steps") > paused["readings"][i - 1]["steps"]);
  const std::string verdict = paused.at("verdict");
  CHECK_THAT(verdict, Catch::StartsWith("held: ") || Catch::StartsWith("lost_in_time: ") ||
                          Catch::StartsWith("not judged: "));
  // The ring is the chase past the last level: its size follows this machine's caches.
  const std::string ring = raycurve::sim::size_text(paused.at("bytes").get<uint64_t>());
  CHECK(text.find("pause test (a " + ring + " ring chased") != std::string::npos);
  // (the text comes from another probe, whose verdict may differ)
  CHECK((text.find("\n  held: at ") != std::string::npos ||
         text.find("\n  lost_in_time: at ") != std::string::npos ||
         text.find("\n  not judged: ") != std::string::npos));
}

TEST_CASE("probe takes the pause test at the sizes and pauses asked for and refuses bad ones",
          "[cli][probe]") {
  const auto r = run({"probe", "--json", "--pause-sizes", "16K,2M", "--pauses", "0,40,120"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j.at("pause_tests").size() == 2);
  CHECK(j["pause_tests"][0].at("bytes") == 16 << 10);
  CHECK(j["pause_tests"][1].at("bytes") == 2 << 20);
  for (const auto& t : j["pause_tests"]) {
    REQUIRE(t.at("readings").size() == 3);
    CHECK(t["readings"][1].at("requested_ns") == 40);
    CHECK(t["readings"][2].at("requested_ns") == 120);
  }
  // Each bad value exits 2 with one line naming the option, before anything is measured.
  for (const char* bad :
       {"--pause-sizes 4Q", "--pause-sizes 0", "--pause-sizes 8", "--pause-sizes 4M,,8M", "--pause-sizes 2G",
        "--pauses 10,20", "--pauses 0", "--pauses 0,50,20", "--pauses 0,20000", "--pauses 0,x"}) {
    const auto b = run({"probe", bad});
    INFO(bad << " -> " << b.err);
    CHECK(b.status == 2);
    CHECK(lines(b.err) == 1);
    CHECK(b.err.find(std::string(bad).substr(0, std::string(bad).find(' '))) != std::string::npos);
    CHECK(b.out.empty());
  }
}

TEST_CASE("probe --no-chases gives caches and counters and says why it has no latencies", "[cli][probe]") {
  const auto r = run({"probe", "--json", "--no-chases"});
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK_FALSE(j.at("caches").empty());
  CHECK(j.at("counters").at("software").at("ok") == true);
  CHECK(j["counters"].contains("self_check"));
  const auto& costs = j.at("miss_costs");
  CHECK(costs.at("reason") == "skipped by --no-chases");
  CHECK(costs.at("levels").empty());
  CHECK(costs.at("usable") == false);
  // The line the chases would have taken: the first simulated level's.
  const auto& top = j.at("simulated").at("levels");
  CHECK(costs.at("line_bytes") ==
        (top.empty()
             ? 64u
             : std::max<uint32_t>(8, raycurve::sim::parse_level_spec(top[0].get<std::string>()).line)));
  CHECK(j.at("pause_tests").empty());
  CHECK(j.at("pause_tests_reason") == "not taken: skipped by --no-chases");
  const auto t = run({"probe", "--no-chases"});
  REQUIRE(t.status == 0);
  CHECK(t.out.find("hardware counters:") != std::string::npos);
  CHECK(t.out.find("\nload latency: not measured (skipped by --no-chases)\n") != std::string::npos);
  CHECK(t.out.find("\npause test: not taken: skipped by --no-chases\n") != std::string::npos);
  // A pause test cannot be asked for with it.
  for (const char* bad : {"--no-chases --pauses 0,20", "--no-chases --pause-sizes 2M"}) {
    const auto b = run({"probe", bad});
    INFO(bad << " -> " << b.err);
    CHECK(b.status == 2);
    CHECK(lines(b.err) == 1);
    CHECK(b.err.find("--no-chases") != std::string::npos);
    CHECK(b.out.empty());
  }
}

TEST_CASE("Every event of every PMU table encodes with Debian's libpfm4 (PMU forced)", "[cli][probe]") {
  // LIBPFM_FORCE_PMU makes libpfm treat the named PMU as present, so each table is checked on any host;
  // the chases, which take most of a probe's time and do not touch the tables, are left out.
  const struct {
    const char* family;
    std::vector<const char*> pmus;
  } tables[] = {{"intel_core", {"skl", "skx", "clx", "icl", "icx", "spr"}},
                {"amd_zen3", {"amd64_fam19h_zen3", "amd64_fam19h_zen4"}},
                {"amd_zen2", {"amd64_fam17h_zen2"}}};
  for (const auto& t : tables)
    for (const char* pmu : t.pmus) {
      const auto r = run({"probe", "--json", "--no-chases"}, {{std::string("LIBPFM_FORCE_PMU=") + pmu}});
      INFO(pmu << ": " << r.err);
      REQUIRE(r.status == 0);
      const auto j = nlohmann::json::parse(r.out);
      const auto& c = j.at("counters");
      CHECK(c.at("family") == t.family);
      CHECK(c.at("pmu").at("name") == pmu);
      for (const auto& e : c.at("events")) {
        INFO(e.at("key"));
        CHECK_FALSE(e.at("event").is_null());
      }
    }
}

TEST_CASE("render writes the same PNG for every layout and prints its counts", "[cli][render]") {
  std::string first;
  for (const char* layout : {"scanline", "morton", "hilbert", "bricked"}) {
    const fs::path png = scratch() / (std::string(layout) + ".png");
    const auto r = run({"render", "--scene", "vessels", "--image", "32,24", "--filter", "tricubic",
                        "--gradient", "central", "--layout", layout, "--out", png.string()});
    INFO(layout << ": " << r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.find("voxel fetches") != std::string::npos);
    const std::string bytes = slurp(png);
    CHECK(bytes.substr(1, 3) == "PNG");
    if (first.empty()) first = bytes;
    CHECK(bytes == first);
  }
  const fs::path trace = scratch() / "render.din";
  const auto r = run({"render", "--scene", "engine", "--image", "8,8", "--filter", "nearest", "--trace",
                      trace.string(), "--out", (scratch() / "t.png").string()});
  REQUIRE(r.status == 0);
  const auto s = run({"simulate", "--trace", trace.string(), "--cache", "L1=32K:8:64", "--json"});
  REQUIRE(s.status == 0);
  CHECK(nlohmann::json::parse(s.out).at("trace_accesses").get<uint64_t>() > 0);
  // The binary format, by name or by --trace-format: the same accesses, about a quarter of the bytes
  // (voxels and lookups alternate in size, so most records carry one).
  const fs::path bin = scratch() / "render.bin", named = scratch() / "render-bin.trace";
  for (const Args& args :
       {Args{"--trace", bin.string()}, Args{"--trace-format", "bin", "--trace", named.string()}}) {
    const auto b = run(Args{"render", "--scene", "engine", "--image", "8,8", "--filter", "nearest"} + args +
                       Args{"--out", (scratch() / "t.png").string()});
    REQUIRE(b.status == 0);
  }
  CHECK(slurp(bin).substr(0, 7) == "RCTRACE");
  CHECK(slurp(named).substr(0, 7) == "RCTRACE");
  CHECK(slurp(bin).size() * 3 < slurp(trace).size());
  // The volume's address differs between runs, its 64-byte alignment does not: the same line accesses.
  const auto sb = run({"simulate", "--trace", bin.string(), "--cache", "L1=32K:8:64", "--json"});
  REQUIRE(sb.status == 0);
  const auto jd = nlohmann::json::parse(s.out), jb = nlohmann::json::parse(sb.out);
  CHECK(jb.at("trace_accesses") == jd.at("trace_accesses"));
  CHECK(jb.at("levels")[0].at("accesses") == jd.at("levels")[0].at("accesses"));
}

TEST_CASE("render keeps an existing trace when it fails, and leaves no partial file", "[cli][render]") {
  const fs::path dir = scratch() / "keep";
  fs::create_directories(dir);
  const fs::path trace = dir / "t.din";
  write_file(trace, "r 0 4\n");
  // The image cannot be written (its path is a directory): exit 1, after the trace was written.
  const auto r = run(
      {"render", "--scene", "engine", "--image", "8,8", "--trace", trace.string(), "--out", dir.string()});
  CHECK(r.status == 1);
  CHECK(slurp(trace) == "r 0 4\n");
  CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
  CHECK(run({"render", "--scene", "engine", "--trace-format", "elf", "--trace", trace.string(), "--out",
             (scratch() / "x.png").string()})
            .status == 2);
}

TEST_CASE("render refuses bad volume files with exit 1", "[cli][render]") {
  const fs::path bad = scratch_file("bad.den", "not a density file at all, far too short");
  auto r = run({"render", "--volume", bad.string(), "--out", (scratch() / "x.png").string()});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  r = run(
      {"render", "--volume", (scratch() / "volume.nrrd").string(), "--out", (scratch() / "x.png").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("volume.nrrd") != std::string::npos);
  r = run({"render", "--volume", scratch_file("x.nii", std::string(500, 'x')).string(), "--out",
           (scratch() / "x.png").string()});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  const fs::path raw = scratch_file("cube_4x4x4_uint8.raw", std::string(64, char(200)));
  r = run({"render", "--volume", raw.string(), "--image", "8,8", "--out", (scratch() / "raw.png").string()});
  CHECK(r.status == 0);
  r = run({"render", "--volume", raw.string(), "--dims", "8,8,1", "--type", "uint8", "--image", "8,8",
           "--out", (scratch() / "raw.png").string()});
  CHECK(r.status == 0);
  r = run({"render", "--volume", raw.string(), "--dims", "8,8,2", "--type", "uint8", "--out",
           (scratch() / "raw.png").string()});
  CHECK(r.status == 1);
  r = run({"render", "--volume", raw.string(), "--dims", "8,8,1", "--out", (scratch() / "raw.png").string()});
  CHECK(r.status == 2);
  r = run({"render", "--scene", "engine", "--tf", scratch_file("tf.json", "{\"points\": 3}").string(),
           "--out", (scratch() / "x.png").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("tf.json") != std::string::npos);
}

TEST_CASE("crosscheck without valgrind says what is missing and how to install it", "[cli][crosscheck]") {
  const fs::path out = scratch() / "crosscheck-none.json";
  const auto r = run({"crosscheck", "--out", out.string()}, {{"PATH=/nonexistent"}});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("valgrind is not installed") != std::string::npos);
  CHECK(r.err.find("apt-get install valgrind") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE("crosscheck reports a valgrind failure with valgrind's message and keeps the old report",
          "[cli][crosscheck]") {
  if (run_program({"valgrind", "--version"}).status != 0) {
    WARN("skipped: valgrind is not installed (bash scripts/setup.sh installs it)");
    return;
  }
  // 24K in 2 ways of 64 bytes is 192 sets: raycurve's simulator takes it, cachegrind does not.
  const fs::path out = scratch_file("crosscheck-kept.json", "{\"kept\": true}\n");
  const auto r = run({"crosscheck", "--layout", "scanline", "--image", "2,2", "--l1", "24K:2:64", "--ll",
                      "1M:16:64", "--out", out.string()});
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("valgrind failed on the engine/scanline/trilinear/central/straight render") !=
        std::string::npos);
  CHECK(r.err.find("Cache set count is not a power of two") != std::string::npos);
  CHECK(slurp(out) == "{\"kept\": true}\n");
}

TEST_CASE("crosscheck refuses bad options with exit 2, one line each", "[cli][crosscheck]") {
  for (const char* args : {"--gradient precomputed", "--image 0,4", "--image 4", "--l1 48K:12", "--ll big",
                           "--camera 17", "--step 0", "--jobs 0", "--scene nowhere", "--layout zigzag"}) {
    INFO(args);
    const auto r = run({"crosscheck", args, "--out", (scratch() / "never.json").string()});
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
  }
  CHECK_FALSE(fs::exists(scratch() / "never.json"));
}

TEST_CASE("simulate --threads partitions the sets exactly, and says when it cannot", "[cli][simulate]") {
  std::string text;
  for (int i = 0; i < 60000; ++i)
    text += (i % 5 ? "r " : "w ") + hex(0x100000 + uint64_t(i) * 7919 % 400000 * 4) + " 4\n";
  const fs::path trace = scratch_file("threads.din", text);
  const Args cache = words("--cache L1=8K:4:64 --cache L2=64K:8:64 --no-classify --json");
  const auto one = nlohmann::json::parse(run(Args{"simulate", "--trace", trace.string()} + cache).out);
  for (const char* how : {" --threads 2 --read-first", " --threads 4 --read-first", " --threads 2",
                          " --threads 2 --read-first --skip 100 --limit 50000"}) {
    INFO(how);
    const auto r = run(Args{"simulate", "--trace", trace.string()} + cache + words(how));
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j.at("threads").at("asked").get<uint32_t>() >= 2);
    if (std::string(how).find("--skip") == std::string::npos) {
      CHECK(j.at("levels") == one.at("levels"));
    } else {
      const auto cut = nlohmann::json::parse(
          run(Args{"simulate", "--trace", trace.string()} + cache + Args{"--skip", "100", "--limit", "50000"})
              .out);
      CHECK(j.at("levels") == cut.at("levels"));
    }
    // As many as this process's CPUs allow (the reading thread takes one unless the trace is read first).
    CHECK(j.at("threads").at("used").get<uint32_t>() >= 1);
    if (j.at("threads").at("used") != j.at("threads").at("asked"))
      CHECK(j.at("threads").contains("why_fewer"));
  }
  // Miss classification and random replacement stay on one thread, saying why.
  const auto classified = run({"simulate", "--trace", trace.string(), "--cache", "L1=8K:4:64", "--classify",
                               "--threads", "2", "--read-first"});
  REQUIRE(classified.status == 0);
  CHECK(classified.out.find("threads: 1 of 2 asked, each simulating a partition of the sets; fewer: miss "
                            "classification's fully associative shadow spans every set") !=
        std::string::npos);
  const auto random =
      nlohmann::json::parse(run({"simulate", "--trace", trace.string(), "--cache", "L1=8K:4:64:random",
                                 "--no-classify", "--threads", "2", "--read-first", "--json"})
                                .out);
  CHECK(random.at("threads").at("used") == 1);
  CHECK(random.at("threads").at("why_fewer") ==
        "level L1 replaces at random, by one sequence for all its sets");
  for (const char* bad : {" --threads 0", " --threads x", " --threads 2 --sweep sizes=1K,ways=1,line=64"}) {
    INFO(bad);
    CHECK(run(Args{"simulate", "--trace", trace.string()} + words(bad)).status == 2);
  }
}

namespace {

std::string published(const std::string& name) {
  return std::string(RAYCURVE_TEST_DIR) + "/../reports/published/" + name;
}

}  // namespace

TEST_CASE("summary prints a report's summary within a screen, the details with --verbose", "[cli][summary]") {
  for (const char* name : {"dev-vm-epyc-2core-run.json", "dev-vm-epyc-zen4-pmu-pooled-4-runs.json"}) {
    INFO(name);
    const auto r = run({"summary", published(name)});
    REQUIRE(r.status == 0);
    CHECK(lines(r.out) <= 40);
    CHECK(r.out.find("L1 miss/filter app") != std::string::npos);
    CHECK(r.out.find("report: " + published(name) + " (72 experiments)") != std::string::npos);
    // A flagged fit is one line saying so, not its numbers.
    CHECK((r.out.find("+- ") == std::string::npos || r.out.find("flagged: negative") == std::string::npos));
    const auto v = run({"summary", "--verbose", published(name)});
    REQUIRE(v.status == 0);
    CHECK(lines(v.out) > lines(r.out));
    CHECK(v.out.find("fed every load of the render") != std::string::npos);
    CHECK(r.out.find("fed every load of the render") == std::string::npos);
  }
  // On the 2-core run both fits are flagged: each one line naming its flags.
  const auto r = run({"summary", published("dev-vm-epyc-2core-run.json")});
  CHECK(r.out.find("  tricubic   flagged: negative ns_per_L2_miss;") != std::string::npos);
  const auto v = run({"summary", "--verbose", published("dev-vm-epyc-2core-run.json")});
  CHECK(v.out.find("  tricubic   36 results (30 degrees of freedom), R^2 ") != std::string::npos);
  // The pooled run's measured fits are determined: shown with their prices.
  const auto p = run({"summary", published("dev-vm-epyc-zen4-pmu-pooled-4-runs.json")});
  CHECK(p.out.find("  tricubic   36 results (30 degrees of freedom), R^2 0.99, L1 miss 8.3 +- 3.5 ns") !=
        std::string::npos);
  CHECK(p.out.find("pooled: 4 runs") != std::string::npos);
  // A thesis sweep's summary is its claims' verdicts; --verbose adds what each measured.
  const auto t = run({"summary", published("dev-vm-epyc-2core-thesis.json")});
  REQUIRE(t.status == 0);
  CHECK(t.out.find("thesis claim") != std::string::npos);
  CHECK(t.out.find("scanline_2_3x") != std::string::npos);
  CHECK(t.out.find("measured: {") == std::string::npos);
  CHECK(t.out.find("scanline_2_3x          yes ") != std::string::npos);  // an older report's `holds`
  CHECK(run({"summary", "--verbose", published("dev-vm-epyc-2core-thesis.json")}).out.find("measured: {") !=
        std::string::npos);
}

TEST_CASE("summary and export refuse what is not a report with exit 1, an unknown format with exit 2",
          "[cli][summary]") {
  const fs::path dir = scratch() / "summary-bad";
  fs::create_directories(dir);
  const auto write = [&](const char* name, const std::string& text) {
    write_file(dir / name, text);
    return (dir / name).string();
  };
  const std::string not_json = write("notjson.json", "{oops"),
                    probe = published("dev-vm-epyc-zen4-pmu-probe.json");
  const std::string newer =
      write("newer.json", R"({"schema":"raycurve-report/9","context":{},"results":[]})");
  for (const Args& cmd : {Args{"summary"}, Args{"export", "--format", "csv"}}) {
    INFO(cmd);
    for (const auto& [file, says] : std::vector<std::pair<std::string, std::string>>{
             {not_json, ": not JSON"},
             {probe, ": not a raycurve report (no \"schema\")"},
             {newer, ": schema 'raycurve-report/9' is of a newer raycurve"},
             {(dir / "absent.json").string(), ": cannot open the report"}}) {
      const auto r = run(cmd + Args{file});
      CHECK(r.status == 1);
      CHECK(r.err.starts_with("raycurve: " + file + says));
      CHECK(lines(r.err) == 1);
      CHECK(r.out.empty());
    }
  }
  // A cross-check report has a summary (its table), but no results to export.
  const auto cc = run({"summary", published("crosscheck-48K-12.json")});
  CHECK(cc.status == 0);
  CHECK(cc.out.find("L1 ranking, ") != std::string::npos);
  const auto ce = run({"export", "--format", "csv", published("crosscheck-48K-12.json")});
  CHECK(ce.status == 1);
  CHECK(ce.err.starts_with("raycurve: " + published("crosscheck-48K-12.json") +
                           ": schema 'raycurve-crosscheck', expected a raycurve report"));
  const auto f = run({"export", "--format", "xml", published("dev-vm-epyc-2core-run.json")});
  CHECK(f.status == 2);
  CHECK(f.err.find("--format") != std::string::npos);
  CHECK(f.err.find("gbench") != std::string::npos);
  CHECK(f.err.find("markdown") != std::string::npos);
  CHECK(lines(f.err) == 1);
  CHECK(run({"export", published("dev-vm-epyc-2core-run.json")}).status == 2);  // --format is required
  CHECK(run({"summary"}).status == 2);
  // A thesis sweep has no times for Google Benchmark's format: exit 1 saying so; csv has its rows.
  const auto g = run({"export", "--format", "gbench", published("dev-vm-epyc-2core-thesis.json")});
  CHECK(g.status == 1);
  CHECK(g.err.find("simulated, not timed") != std::string::npos);
}

TEST_CASE("export writes a report as Google Benchmark JSON, CSV and a Markdown table", "[cli][summary]") {
  const std::string report = published("dev-vm-epyc-zen4-pmu-run.json");
  const auto j = nlohmann::json::parse(slurp(report));
  const auto g = run({"export", "--format", "gbench", report});
  REQUIRE(g.status == 0);
  const auto gb = nlohmann::json::parse(g.out);
  REQUIRE(gb.at("benchmarks").size() == j.at("results").size());
  CHECK(gb.at("benchmarks")[0].at("real_time") == j["results"][0]["time"]["median_s"].get<double>() * 1e9);
  const auto c = run({"export", "--format", "csv", report});
  REQUIRE(c.status == 0);
  CHECK(lines(c.out) == j.at("results").size() + 1);
  CHECK(c.out.starts_with("name,scene,layout,voxel,filter,gradient,rays,image,step,cameras,"));
  const auto m = run({"export", "--format", "markdown", report});
  REQUIRE(m.status == 0);
  CHECK(lines(m.out) == j.at("results").size() + 2);
  CHECK(m.out.find("L1 demand miss/app (measured)") != std::string::npos);
  // --out writes the file whole and prints nothing; an unwritable one exits 1 and keeps what was there.
  const fs::path out = scratch() / "export" / "r.csv";
  fs::create_directories(out.parent_path());
  const auto w = run({"export", "--format", "csv", "--out", out.string(), report});
  REQUIRE(w.status == 0);
  CHECK(w.out.empty());
  CHECK(slurp(out) == c.out);
  const auto bad = run({"export", "--format", "csv", "--out", out.string() + "/under-a-file.csv", report});
  CHECK(bad.status == 1);
  CHECK(lines(bad.err) == 1);
  // The thesis sweep exports its rows.
  const std::string thesis = published("dev-vm-epyc-2core-thesis.json");
  const auto tc = run({"export", "--format", "csv", thesis});
  REQUIRE(tc.status == 0);
  CHECK(lines(tc.out) == nlohmann::json::parse(slurp(thesis))["thesis"]["rows"].size() + 1);
  CHECK(tc.out.starts_with("volume,layout,filter,rays,cache_bytes,ways,line_bytes,accesses,misses,"));
}

namespace {

// The subcommands `raycurve --help` lists, and the options `raycurve SUB --help` lists (but --help and
// --help-all, which every subcommand has).
std::vector<std::string> help_subcommands() {
  const std::string help = run({"--help"}, {{"COLUMNS=200"}}).out;
  std::vector<std::string> subs;
  std::istringstream in(help.substr(help.find("Subcommands:\n") + 13));
  for (std::string line; std::getline(in, line);)
    if (line.size() > 2 && line.starts_with("  ") && line[2] != ' ')
      subs.push_back(line.substr(2, line.find(' ', 2) - 2));
  return subs;
}

// Every "--word" in `text`.
std::set<std::string> long_options(const std::string& text) {
  std::set<std::string> out;
  for (size_t i = text.find("--"); i != std::string::npos; i = text.find("--", i + 2)) {
    if (i > 0 && (std::isalnum(static_cast<unsigned char>(text[i - 1])) || text[i - 1] == '-')) continue;
    size_t j = i + 2;
    while (j < text.size() && (std::islower(static_cast<unsigned char>(text[j])) ||
                               std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '-'))
      ++j;
    if (j > i + 2) out.insert(text.substr(i, j - i));
  }
  return out;
}

std::set<std::string> help_options(const std::string& sub) {
  const std::string help = run({sub, "--help"}, {{"COLUMNS=200"}}).out;
  std::set<std::string> out;
  std::istringstream in(help);
  for (std::string line; std::getline(in, line);) {
    if (!line.starts_with("  -")) continue;
    std::string name = line.substr(2, line.find(' ', 2) - 2);
    if (name.starts_with("-h,")) name = name.substr(3);
    if (name != "--help" && name != "--help-all") out.insert(name);
  }
  return out;
}

}  // namespace

TEST_CASE("docs/commands.md has a section for every subcommand, its synopsis every option of --help",
          "[cli][docs]") {
  const std::string doc = slurp(std::string(RAYCURVE_TEST_DIR) + "/../docs/commands.md");
  const auto subs = help_subcommands();
  REQUIRE(subs.size() >= 12);
  std::set<std::string> sections;
  for (size_t at = doc.find("\n## `raycurve "); at != std::string::npos;
       at = doc.find("\n## `raycurve ", at + 1))
    sections.insert(doc.substr(at + 14, doc.find('`', at + 14) - at - 14));
  CHECK(sections == std::set<std::string>(subs.begin(), subs.end()));
  for (const std::string& sub : subs) {
    INFO("raycurve " << sub);
    const size_t at = doc.find("\n## `raycurve " + sub + "`");
    REQUIRE(at != std::string::npos);
    const size_t end = doc.find("\n## ", at + 1);
    const std::string section = doc.substr(at, end == std::string::npos ? std::string::npos : end - at);
    // The synopsis: the section's first code block.
    const size_t open = section.find("```");
    REQUIRE(open != std::string::npos);
    const size_t body = section.find('\n', open) + 1;
    const std::string synopsis = section.substr(body, section.find("```", body) - body);
    CHECK(synopsis.find("raycurve " + sub) != std::string::npos);
    CHECK(long_options(synopsis) == help_options(sub));  // each way: none missing, none extra
  }
}

TEST_CASE("--help types every option, wraps to the terminal, and errors point to the subcommand's help",
          "[cli][docs]") {
  for (const std::string& sub : help_subcommands()) {
    INFO("raycurve " << sub);
    const auto h = run({sub, "--help"}, {{"COLUMNS=72"}});
    REQUIRE(h.status == 0);
    std::istringstream in(h.out);
    for (std::string line; std::getline(in, line);) {
      INFO(line);
      CHECK(line.find(" TEXT") == std::string::npos);  // a value's kind, or its choices, not TEXT
      // Wrapped at 72 but for a word that alone is longer.
      if (line.size() > 72) CHECK(line.find(' ', line.find_first_not_of(' ')) == std::string::npos);
    }
  }
  const auto r = run({"run", "--help"}, {{"COLUMNS=72"}});
  CHECK(r.out.find("--layout {scanline,morton,hilbert,bricked},...") != std::string::npos);
  CHECK(r.out.find("--image W,H") != std::string::npos);
  // Bad usage ends pointing to that subcommand's help, whether CLI11 or the subcommand refused it.
  const auto e1 = run({"render", "--out", "x.png", "--bogus"});
  CHECK(e1.status == 2);
  CHECK(e1.err.ends_with(" (see raycurve render --help)\n"));
  const auto e2 = run({"run", "--layout", "peano"});
  CHECK(e2.status == 2);
  CHECK(e2.err.ends_with(" (see raycurve run --help)\n"));
  CHECK(lines(e2.err) == 1);
  // One name per concept; the older names still work.
  CHECK(run({"curve", "--layout", "hilbert", "--order", "2", "--encode", "3,1,2"}).out == "20\n");
  CHECK(run({"curve", "--curve", "hilbert", "--order", "2", "--encode", "3,1,2"}).out == "20\n");
  CHECK(run({"curve", "--help"}).out.find("--curve") == std::string::npos);
  CHECK(run({"simulate", "--help"}).out.find("--trace-format") != std::string::npos);
}

TEST_CASE("CITATION.cff gives the version the build reports", "[cli][docs]") {
  const std::string cff = slurp(std::string(RAYCURVE_TEST_DIR) + "/../CITATION.cff");
  CHECK(cff.find("\nversion: " + std::string(raycurve::raycurve_version()) + "\n") != std::string::npos);
  CHECK(cff.find("license: Apache-2.0") != std::string::npos);
  CHECK(slurp(std::string(RAYCURVE_TEST_DIR) + "/../LICENSE").find("Apache License") != std::string::npos);
}

namespace {

// A real `raycurve ARGS` in the background; once its stderr holds `when`, each of `signals` is sent to it at
// once. Its wait status comes back with what it wrote.
Result run_and_signal(const Args& args, const std::string& when, const std::vector<int>& signals) {
  Started program(Args{RAYCURVE_BINARY} + args);
  bool exited = false;
  for (int i = 0; i < 60000 && !exited; ++i) {  // a minute at most
    if (program.err_so_far().find(when) != std::string::npos) break;
    exited = program.ended();
    usleep(1000);
  }
  if (!exited)
    for (int sig : signals) kill(program.pid(), sig);
  const Result r = program.wait();
  INFO("stderr: " << r.err);
  CHECK_FALSE(exited);  // it was still running when its stderr said `when`
  return r;
}

// What a run stopped by `sig` must show: it exited 128 + sig, leaving a report that follows the schema.
// Returns that report.
nlohmann::json stopped_report(const Result& r, int sig, const fs::path& report) {
  REQUIRE(WIFEXITED(r.wait_status));
  CHECK(WEXITSTATUS(r.wait_status) == 128 + sig);
  CHECK(schema_violation(report) == "");
  return nlohmann::json::parse(slurp(report));
}

// The last "run: K/N" step that stderr logged.
size_t last_step(const std::string& err) {
  const size_t at = err.rfind("run: ");
  REQUIRE(at != std::string::npos);
  return std::stoul(err.substr(at + 5));
}

}  // namespace

TEST_CASE("SIGINT, SIGTERM and SIGHUP stop run after its step with every finished experiment kept",
          "[cli][signals]") {
  const fs::path report = scratch() / "signalled" / "report.json";
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    INFO("signal " << sig);
    fs::remove(report);
    // Back to back with one repetition: three steps an experiment (warm-up, timing, simulation), each
    // experiment reported as soon as its simulation ends. Stopped after its 7th step or a little later.
    const auto r = run_and_signal({"run", "--quick", "--no-chases", "--order", "back-to-back",
                                   "--progress-every", "0", "--out", report.string()},
                                  "run: 7/48", {sig});
    const auto j = stopped_report(r, sig, report);
    CHECK(j.at("partial") == true);
    // Every experiment whose last step was logged, and no other.
    const size_t steps = last_step(r.err);
    CHECK(steps >= 7);
    CHECK(steps < 48);
    CHECK(j.at("results").size() == steps / 3);
    for (const auto& e : j["results"]) CHECK(e.at("time").at("repetitions") == 1);
    CHECK(r.out.find("partial: interrupted") != std::string::npos);
  }
  // In a round robin an experiment is finished once every pass ran: stopped in the first pass, none is.
  fs::remove(report);
  const auto early =
      run_and_signal({"run", "--quick", "--no-chases", "--progress-every", "0", "--out", report.string()},
                     "run: 1/48", {SIGTERM});
  CHECK(stopped_report(early, SIGTERM, report).at("results").empty());
  // Stopped in the studies after the experiments: all of them kept, the report partial.
  fs::remove(report);
  const auto late = run_and_signal({"run", "--quick", "--no-chases", "--samples", "20000", "--progress-every",
                                    "0", "--out", report.string()},
                                   "(coherence study)", {SIGHUP});
  const auto lj = stopped_report(late, SIGHUP, report);
  CHECK(lj.at("partial") == true);
  CHECK(lj.at("results").size() == 16);
  // The thesis sweep likewise: stopped after its first configuration, with that one's rows.
  fs::remove(report);
  const auto t = run_and_signal({"run", "--sweep", "thesis", "--quick", "--scene", "engine",
                                 "--progress-every", "0", "--out", report.string()},
                                "thesis sweep: 1/", {SIGINT});
  const auto tj = stopped_report(t, SIGINT, report);
  CHECK(tj.at("partial") == true);
  CHECK_FALSE(tj.at("thesis").at("rows").empty());
}

TEST_CASE("A second signal ends run at once and leaves the report that was there", "[cli][signals]") {
  const fs::path report = scratch() / "signalled" / "kept.json";
  fs::create_directories(report.parent_path());
  write_file(report, "the report that was there\n");
  REQUIRE(slurp(report) == "the report that was there\n");
  // Two different signals at once are both delivered (the same one twice may be merged into one).
  const auto r = run_and_signal({"run", "--quick", "--no-chases", "--order", "back-to-back",
                                 "--progress-every", "0", "--out", report.string()},
                                "run: 4/48", {SIGTERM, SIGINT});
  REQUIRE(WIFSIGNALED(r.wait_status));
  CHECK((WTERMSIG(r.wait_status) == SIGTERM || WTERMSIG(r.wait_status) == SIGINT));
  CHECK(slurp(report) == "the report that was there\n");
  CHECK(r.out.find("report: ") == std::string::npos);
  // --quiet: no progress at all, and a run that is not stopped exits 0.
  const auto q = run({"run", "--quick", "--no-chases", "--quiet", "--out", report.string()});
  CHECK(q.status == 0);
  CHECK(q.err.empty());
}

TEST_CASE("merge refuses a shard of another run with exit 1 naming it, joins it with --force, flagged",
          "[cli][merge]") {
  const fs::path dir = scratch() / "merge-check";
  fs::create_directories(dir);
  const std::string s0 = (dir / "s0.json").string(), s1 = (dir / "s1.json").string(),
                    other = (dir / "other.json").string(), out = (dir / "merged.json").string();
  const Args quick = words("run --quick --no-chases --quiet --layout scanline,morton --filter trilinear");
  REQUIRE(run(quick + Args{"--shard", "0/2", "--out", s0}).status == 0);
  REQUIRE(run(quick + Args{"--shard", "1/2", "--out", s1}).status == 0);
  REQUIRE(run(quick + Args{"--shard", "1/2", "--image", "8,8", "--out", other}).status == 0);
  const auto ok = run({"merge", "--out", out, s0, s1});
  CHECK(ok.status == 0);
  CHECK(ok.out.find("merged 2 of 2 shards") != std::string::npos);
  const auto bad = run({"merge", "--out", out, s0, other});
  CHECK(bad.status == 1);
  CHECK(lines(bad.err) == 1);
  CHECK(bad.err.starts_with("raycurve: " + other + " and " + s0 + " differ in context.suite.matrix ("));
  const auto forced = run({"merge", "--force", "--out", out, s0, other});
  CHECK(forced.status == 0);
  CHECK(forced.out.find("flagged: forced: merged with --force, the shards differ in context.suite.matrix") !=
        std::string::npos);
  CHECK(schema_violation(out) == "");
  CHECK(nlohmann::json::parse(slurp(out))["context"]["merged"]["forced"][0]["field"] ==
        "context.suite.matrix");
  CHECK(run({"summary", out}).out.find("flagged: forced: merged with --force") != std::string::npos);
  // A missing shard: merged, partial, and named.
  const auto half = run({"merge", "--out", out, s0});
  CHECK(half.status == 0);
  CHECK(half.out.find("partial, missing shard 1") != std::string::npos);
  // A shard index out of range is bad usage.
  const auto range = run(quick + Args{"--shard", "2/2", "--out", s0});
  CHECK(range.status == 2);
  CHECK(range.err.find("--shard") != std::string::npos);
}
