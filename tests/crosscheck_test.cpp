// The cachegrind cross-check: cachegrind's files and messages read as they are (real ones, saved in
// tests/crosscheck/), the rankings, and, where valgrind is installed, the real cross-check of the native
// render against the traced one.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "raycurve/crosscheck.hpp"
#include "raycurve/error.hpp"
#include "raycurve/sim/spec.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace raycurve::test;

namespace {

const std::string kFixtures = std::string(RAYCURVE_TEST_DIR) + "/crosscheck/";

bool have_valgrind() {
  return run_program({"valgrind", "--version"}).status == 0;
}

// The cross-check of `args` with its report parsed; fails the test where the command fails.
nlohmann::json crosscheck(const Args& args, const std::string& name) {
  const fs::path out = scratch() / (name + ".json");
  const auto r = run(Args{"crosscheck"} + args + Args{"--out", out.string()});
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(schema_violation(out) == "");
  return nlohmann::json::parse(slurp(out));
}

}  // namespace

TEST_CASE("parse_cachegrind reads the totals of a real cachegrind output file") {
  // tests/crosscheck/sigill.cg: cachegrind 3.19's output (its per-line counts cut short) for a program that
  // ends on an AVX-512 instruction; its summary line holds the totals.
  const auto c = raycurve::parse_cachegrind(slurp(kFixtures + "sigill.cg"), "sigill.cg");
  CHECK(c.ir == 127300);
  CHECK(c.dr == 28728);
  CHECK(c.d1mr == 1092);
  CHECK(c.dlmr == 966);
  CHECK(c.dw == 9740);
  CHECK(c.d1mw == 327);
  CHECK(c.dlmw == 305);
  // The events may come in another order: the columns follow the events line.
  const auto d = raycurve::parse_cachegrind("events: D1mr Dr DLmr\nsummary: 3 10 1\n", "x");
  CHECK(d.dr == 10);
  CHECK(d.d1mr == 3);
  CHECK(d.dlmr == 1);
}

TEST_CASE("parse_cachegrind refuses what is not a whole cachegrind output file, naming it") {
  using Catch::Matchers::Contains;
  using raycurve::InputError;
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("summary: 1 2\n", "f.cg"),
                    Contains("f.cg") && Contains("events:"));
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("events: Dr D1mr DLmr\n", "f.cg"), Contains("summary:"));
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("events: Dr D1mr DLmr\nsummary: 1 2\n", "f.cg"),
                    Contains("2 counts for 3 events"));
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("events: Dr D1mr DLmr\nsummary: 1 x 2\n", "f.cg"),
                    Contains("'x' is not a count"));
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("events: Dr D1mr DLmr\nsummary: 1 -2 2\n", "f.cg"),
                    Contains("'-2' is not a count"));
  // Without --cache-sim=yes cachegrind counts instructions alone.
  CHECK_THROWS_WITH(raycurve::parse_cachegrind("events: Ir\nsummary: 5\n", "f.cg"),
                    Contains("--cache-sim=yes"));
  CHECK_THROWS_AS(raycurve::parse_cachegrind("", "f.cg"), InputError);
}

TEST_CASE("valgrind_reason picks valgrind's own line about a failure") {
  // tests/crosscheck/sigill.log: valgrind 3.19 on a program with an AVX-512 instruction.
  CHECK(raycurve::valgrind_reason(slurp(kFixtures + "sigill.log"))
            .rfind("vex amd64->IR: unhandled instruction bytes: 0x62 0xF1 0xFD 0x48", 0) == 0);
  // A cache valgrind refuses (its words for a set count that is not a power of two).
  CHECK(raycurve::valgrind_reason("valgrind: Cache set count is not a power of two.\n") ==
        "valgrind: Cache set count is not a power of two.");
  CHECK(
      raycurve::valgrind_reason("==12== Process terminating with default action of signal 11 (SIGSEGV)\n") ==
      "Process terminating with default action of signal 11 (SIGSEGV)");
  CHECK(raycurve::valgrind_reason("") == "no message");
}

TEST_CASE("cachegrind_option gives valgrind a level as size,ways,line") {
  CHECK(raycurve::cachegrind_option("--D1", raycurve::sim::parse_level_spec("L1=48K:12:64")) ==
        "--D1=49152,12,64");
  CHECK(raycurve::cachegrind_option("--LL", raycurve::sim::parse_level_spec("L3=32M:16:64")) ==
        "--LL=33554432,16,64");
}

TEST_CASE("crosscheck_ranking orders each group's layouts by L1 misses and says whether the orders agree") {
  const auto row = [](const char* scene, const char* layout, int64_t cg, int64_t sim) {
    return nlohmann::json{{"scene", scene},
                          {"layout", layout},
                          {"filter", "trilinear"},
                          {"gradient", "central"},
                          {"rays", "straight"},
                          {"cachegrind", {{"d1_read_misses", cg}}},
                          {"simulated", {{"all", {{"l1_misses", sim}}}}}};
  };
  const nlohmann::json rows = {row("engine", "scanline", 300, 290), row("engine", "hilbert", 100, 120),
                               row("engine", "morton", 200, 110), row("brain", "scanline", 50, 40),
                               row("brain", "morton", 20, 21)};
  const nlohmann::json r = raycurve::crosscheck_ranking(rows);
  REQUIRE(r.size() == 2);
  CHECK(r[0]["group"] == "brain trilinear central straight");
  CHECK(r[0]["cachegrind"] == nlohmann::json({"morton", "scanline"}));
  CHECK(r[0]["agree"] == true);
  CHECK(r[1]["cachegrind"] == nlohmann::json({"hilbert", "morton", "scanline"}));
  CHECK(r[1]["simulated_all"] == nlohmann::json({"morton", "hilbert", "scanline"}));
  CHECK(r[1]["agree"] == false);
}

TEST_CASE("Cross-check reports follow reports/crosscheck.schema.json, and the schema refuses a broken one") {
  const std::string published =
      std::string(RAYCURVE_TEST_DIR) + "/../reports/published/crosscheck-48K-12.json";
  CHECK(schema_violation(published) == "");
  nlohmann::json broken = nlohmann::json::parse(slurp(published));
  broken["experiments"][0]["simulated"]["all"].erase("l1_ratio_one_way_less");
  const fs::path bad = scratch() / "crosscheck-broken.json";
  write_file(bad, broken.dump());
  CHECK(schema_violation(bad).find("l1_ratio_one_way_less") != std::string::npos);
}

TEST_CASE(
    "The full traced stream accounts for cachegrind's render read misses on the engine and the vessels") {
#if defined(RAYCURVE_NO_VALGRIND)
  WARN("skipped: " RAYCURVE_NO_VALGRIND);
  return;
#endif
  if (!have_valgrind()) {
    WARN("skipped: valgrind is not installed (bash scripts/setup.sh installs it)");
    return;
  }
  // Both scenes, every layout, trilinear and tricubic, central and no gradients, in a 12-way L1 (these
  // hosts') and an 8-way one; a 1 MiB LL, smaller than the vessels' volume. About 40 s each on 2 cores.
  for (const char* l1 : {"48K:12:64", "32K:8:64"}) {
    const bool twelve = std::string(l1) == "48K:12:64";
    const nlohmann::json report =
        crosscheck({"--scene", "engine,vessels", "--filter", "trilinear,tricubic", "--gradient",
                    "central,none", "--image", "32,32", "--ll", "1M:16:64", "--l1", l1},
                   std::string("grid-") + (twelve ? "12" : "8"));
    REQUIRE(report["experiments"].size() == 32);
    for (const nlohmann::json& x : report["experiments"]) {
      const std::string what = x["scene"].get<std::string>() + " " + x["layout"].get<std::string>() + " " +
                               x["filter"].get<std::string>() + " " + x["gradient"].get<std::string>() +
                               " L1 " + l1;
      INFO(what);
      const nlohmann::json &all = x["simulated"]["all"], &vox = x["simulated"]["voxels"];
      const double ratio = all["l1_ratio"].get<double>(), less = all["l1_ratio_one_way_less"].get<double>();
      // The LL sees nearly every line once whatever the stream: within 1.5%.
      CHECK(all["ll_ratio"].get<double>() == Approx(1.0).margin(0.015));
      // The traced stream is part of what the program loads: it never misses more than cachegrind says
      // (LRU being no strict stack here, within 1%), and every load explains at least what the voxels do.
      CHECK(ratio <= 1.01);
      CHECK(all["l1_misses"].get<int64_t>() >= vox["l1_misses"].get<int64_t>());
      CHECK(all["loads"].get<int64_t>() > vox["loads"].get<int64_t>());
      if (twelve) {
        // Within 5%.
        CHECK(ratio >= 0.95);
      } else if (x["layout"] == "scanline") {
        // In 8 ways the few lines that no trace records (the stack, static data) share sets with the
        // rows, and where they land moves with the binary's layout: two builds of one renderer source
        // gave 0.990 and 0.948 (engine, tricubic, central). Within 6%.
        CHECK(ratio >= 0.94);
      } else {
        // In 8 ways the curve layouts' sets fill: cachegrind then counts up to 2.5x the traced stream's
        // misses (engine, bricked), and lies between the simulated L1 and the same with one way less. A
        // line or so of each set held by what no trace records (the stack) explains the gap.
        CHECK((ratio >= 0.95 || less >= 0.95));
      }
    }
    // In 12 ways the traced stream ranks the layouts as cachegrind does, but for near ties: two layouts
    // whose cachegrind counts are within 1% (vessels, trilinear, central: Morton and Hilbert 0.2% apart)
    // may swap with where the stack and static data land, which moves with the binary and its
    // environment.
    if (twelve)
      for (const nlohmann::json& g : report["ranking"]) {
        INFO(g.dump());
        if (g["agree"] == true) continue;
        const auto& experiments = report["experiments"];
        for (const nlohmann::json& a : experiments)
          for (const nlohmann::json& b : experiments) {
            const auto group = [](const nlohmann::json& x) {
              return x["scene"].get<std::string>() + " " + x["filter"].get<std::string>() + " " +
                     x["gradient"].get<std::string>();
            };
            if (group(a) != group(b) || g["group"].get<std::string>().rfind(group(a), 0) != 0) continue;
            const double ca = a["cachegrind"]["d1_read_misses"].get<double>(),
                         cb = b["cachegrind"]["d1_read_misses"].get<double>();
            const double sa = a["simulated"]["all"]["l1_misses"].get<double>(),
                         sb = b["simulated"]["all"]["l1_misses"].get<double>();
            if (sa < sb && ca > cb) {
              INFO(a["layout"] << " against " << b["layout"] << ": cachegrind " << ca << " and " << cb);
              CHECK(ca - cb <= 0.01 * ca);
            }
          }
      }
  }
}
