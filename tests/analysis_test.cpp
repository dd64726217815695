#include "raycurve/analysis.hpp"

#include <catch2/catch.hpp>

#include <cmath>

#include "raycurve/error.hpp"
#include "raycurve/random.hpp"
#include "raycurve/sim/spec.hpp"

using namespace raycurve;

TEST_CASE("Image RMSE: known answers and a size mismatch refused", "[analysis]") {
  Image a{2, 1, std::vector<uint8_t>(8, 0)}, b = a;
  CHECK(image_rmse(a, b) == 0.0);
  b.rgba[0] = 255;  // one channel of eight off by 1.0
  CHECK(image_rmse(a, b) == Approx(std::sqrt(1.0 / 8)));
  for (auto& v : b.rgba) v = 255;
  CHECK(image_rmse(a, b) == Approx(1.0));
  Image c{1, 1, std::vector<uint8_t>(4, 0)};
  CHECK_THROWS_AS(image_rmse(a, c), InputError);
}

TEST_CASE("Least squares recovers exact coefficients and refuses singular systems", "[analysis]") {
  std::vector<std::vector<double>> x;
  std::vector<double> y;
  for (int i = 1; i <= 12; ++i) {
    const double s = 1e5 * i, l1 = 3e3 * ((i * 7) % 5 + 1), l2 = 40.0 * ((i * 3) % 4 + 1);
    x.push_back({s, l1, l2});
    y.push_back(2e-8 * s + 5e-9 * l1 + 8e-8 * l2);  // 20 ns/sample, 5 ns/L1 miss, 80 ns/L2 miss
  }
  const auto b = least_squares_fit(x, y).b;
  REQUIRE(b.size() == 3);
  CHECK(b[0] == Approx(2e-8).epsilon(1e-6));
  CHECK(b[1] == Approx(5e-9).epsilon(1e-6));
  CHECK(b[2] == Approx(8e-8).epsilon(1e-6));
  for (auto& row : x) row[2] = 2 * row[1];  // collinear
  CHECK(least_squares_fit(x, y).b.empty());
  CHECK(least_squares_fit({{1, 2}}, {1}).b.empty());  // fewer rows than unknowns
}

TEST_CASE("Least squares gives the diagonal of the inverse normal matrix", "[analysis]") {
  // One column: b = sum(xy) / sum(x^2) = 17/14, and (X^T X)^-1 = 1/14.
  auto fit = least_squares_fit({{1}, {2}, {3}}, {1, 2, 4});
  REQUIRE(fit.b.size() == 1);
  CHECK(fit.b[0] == Approx(17.0 / 14));
  CHECK(fit.inverse_diagonal[0] == Approx(1.0 / 14));
  // Two columns: X^T X = [[2, 1], [1, 5]], whose inverse is [[5, -1], [-1, 2]] / 9.
  fit = least_squares_fit({{1, 0}, {0, 2}, {1, 1}}, {1, 1, 1});
  REQUIRE(fit.inverse_diagonal.size() == 2);
  CHECK(fit.inverse_diagonal[0] == Approx(5.0 / 9));
  CHECK(fit.inverse_diagonal[1] == Approx(2.0 / 9));
  // Columns of very different scales (samples against misses): the same inverse, scaled back.
  fit = least_squares_fit({{1e6, 0}, {0, 2e-3}, {1e6, 1e-3}}, {1, 1, 1});
  CHECK(fit.inverse_diagonal[0] == Approx(5.0 / 9 * 1e-12));
  CHECK(fit.inverse_diagonal[1] == Approx(2.0 / 9 * 1e6));
  CHECK(least_squares_fit({{1, 2}, {2, 4}, {3, 6}}, {1, 2, 3}).inverse_diagonal.empty());  // singular
}

namespace {

// Results of two layouts whose times are made of known costs: ns per sample per layout, ns per L1 and
// per L2 miss; L2 misses are `l2_of_l1` times the L1 misses plus a varied part scaled by `spread`.
nlohmann::json priced_results(double ns_l1, double ns_l2, double l2_of_l1, double spread) {
  nlohmann::json results = nlohmann::json::array();
  const double ns_sample[2] = {30, 45};
  for (int i = 0; i < 10; ++i)
    for (int l = 0; l < 2; ++l) {
      const double samples = 1e4 * (i + 1), l1 = 500.0 * ((i * 7 + l) % 6 + 1),
                   l2 = std::round(l2_of_l1 * l1 + spread * 20.0 * ((i * 5 + 3 * l) % 7 + 1));
      const double t = 1e-9 * (ns_sample[l] * samples + ns_l1 * l1 + ns_l2 * l2);
      results.push_back(
          {{"filter", "trilinear"},
           {"layout", l ? "hilbert" : "scanline"},
           {"samples", samples},
           {"time", {{"median_s", t}}},
           {"measured", nullptr},
           {"simulated",
            {{"lru", {{"L1", {{"misses", uint64_t(l1)}}}, {"L2", {{"misses", uint64_t(l2)}}}}}}}});
    }
  return results;
}

nlohmann::json costs_of(double l1, double l2) {
  return {{"levels", {{{"level", "L1"}, {"ns_per_miss", l1}}, {{"level", "L2"}, {"ns_per_miss", l2}}}}};
}

}  // namespace

TEST_CASE("The cost model prices samples per layout and misses per level from results", "[analysis]") {
  const double ns_l1 = 4, ns_l2 = 90;
  nlohmann::json results = priced_results(ns_l1, ns_l2, 0, 1);  // 30 and 45 ns per sample
  const auto m = cost_model(results);
  REQUIRE(m.at("fits").size() == 1);
  const auto& f = m["fits"][0];
  CHECK(f.at("observations") == 20);
  CHECK(f["fit"]["ns_per_L1_miss"].get<double>() == Approx(ns_l1).epsilon(1e-4));
  CHECK(f["fit"]["ns_per_L2_miss"].get<double>() == Approx(ns_l2).epsilon(1e-4));
  CHECK(f["fit"]["r2"].get<double>() == Approx(1.0));
  CHECK(f["fit"]["flags"].empty());
  // An exact model: 20 results less 4 coefficients, and no error to speak of.
  CHECK(f["fit"]["degrees_of_freedom"] == 16);
  CHECK(f["fit"]["ns_per_L1_miss_se"].get<double>() < 1e-3);
  CHECK(f["fit"]["ns_per_L2_miss_se"].get<double>() < 1e-3);
  CHECK(f["layouts"]["scanline"]["ns_per_sample_se"].get<double>() < 1e-3);
  CHECK(f["layouts"]["scanline"]["ns_per_sample"].get<double>() == Approx(30).epsilon(1e-4));
  CHECK(f["layouts"]["hilbert"]["ns_per_sample"].get<double>() == Approx(45).epsilon(1e-4));
  const double share = f["layouts"]["hilbert"]["addressing_share"].get<double>() +
                       f["layouts"]["hilbert"]["memory_share"].get<double>();
  CHECK(share == Approx(1.0));  // an exact model explains all the time
  CHECK(m.at("misses") == "simulated lru");
  // Results without what the model needs (read from a file someone edited, or not simulated) are left
  // out, and the fit is the same.
  nlohmann::json more = results;
  for (const char* drop : {"samples", "layout", "time", "simulated"}) {
    nlohmann::json r = results[0];
    r.erase(drop);
    more.push_back(r);
  }
  nlohmann::json typed = results[0];
  typed["layout"] = 3;
  more.push_back(typed);
  typed = results[0];
  typed["simulated"]["lru"]["L1"] = "not counted";
  more.push_back(typed);
  const auto same = cost_model(more);
  CHECK(same["fits"][0].at("observations") == 20);
  CHECK(same["fits"][0]["fit"] == f["fit"]);
  // Noise on the times: the costs found within three standard errors, which are no longer zero. At
  // 0.01% they are determined; at 2% (more than all the L1 misses' time) the L1 cost is not, and says so.
  const auto with_noise = [&](double amplitude) {
    nlohmann::json noisy = results;
    for (size_t i = 0; i < noisy.size(); ++i) {
      auto& t = noisy[i]["time"]["median_s"];
      t = t.get<double>() * (1 + amplitude * (int(i * 7 % 5) - 2) / 2);
    }
    return noisy;
  };
  for (double amplitude : {1e-4, 0.02}) {
    INFO("noise " << amplitude);
    const nlohmann::json model = cost_model(with_noise(amplitude));
    const auto& g = model["fits"][0]["fit"];
    const double se1 = g["ns_per_L1_miss_se"].get<double>(), se2 = g["ns_per_L2_miss_se"].get<double>();
    CHECK(se1 > 0);
    CHECK(se2 > 0);
    CHECK(std::abs(g["ns_per_L1_miss"].get<double>() - ns_l1) < 3 * se1);
    CHECK(std::abs(g["ns_per_L2_miss"].get<double>() - ns_l2) < 3 * se2);
    if (amplitude < 1e-3) {
      CHECK(g["flags"].empty());
      CHECK(se1 < 0.1 * ns_l1);
    } else {
      CHECK_THAT(g["flags"].dump(),
                 Catch::Contains("undetermined ns_per_L1_miss (its standard error exceeds it)"));
    }
  }
  // Times that fall as L2 misses rise: a negative cost, kept and flagged.
  nlohmann::json falling = results;
  for (auto& r : falling)
    r["time"]["median_s"] = r["time"]["median_s"].get<double>() -
                            1e-9 * 2 * ns_l2 * r["simulated"]["lru"]["L2"]["misses"].get<double>();
  const nlohmann::json falling_model = cost_model(falling);
  const auto& h = falling_model["fits"][0]["fit"];
  CHECK(h["ns_per_L2_miss"].get<double>() == Approx(-ns_l2).epsilon(1e-4));
  CHECK(h["flags"] == nlohmann::json::array({"negative ns_per_L2_miss"}));
  // Too few results: no fit, and why.
  results.erase(results.begin() + 3, results.end());
  const auto few = cost_model(results);
  CHECK(few["fits"][0]["fit"].is_null());
  CHECK_THAT(few["fits"][0]["reason"].get<std::string>(), Catch::Contains("coefficients"));
}

TEST_CASE("The calibrated cost model prices misses at given costs and fits each layout's samples",
          "[analysis]") {
  const nlohmann::json results = priced_results(4, 90, 0, 1);
  const nlohmann::json m = cost_model(results, costs_of(4, 90));
  const auto& c = m.at("calibrated");
  CHECK(c.at("ns_per_miss").at("L1") == 4.0);
  CHECK(c.at("ns_per_miss").at("L2") == 90.0);
  CHECK(c.at("levels_not_held").empty());
  // A level flagged not_held (its own chase as slow as memory) is named: its prices are that run's memory.
  nlohmann::json lost = costs_of(4, 90);
  lost["levels"][1]["flags"] = {"not_positive: x", "not_held: the 512K chase that L2 should hold took ..."};
  CHECK(cost_model(results, lost)["calibrated"]["levels_not_held"] == nlohmann::json({"L2"}));
  REQUIRE(c.at("fits").size() == 1);
  const auto& f = c["fits"][0];
  CHECK(f.at("observations") == 20);
  CHECK(f.at("r2").get<double>() == Approx(1.0));
  CHECK(f.at("flags").empty());
  CHECK(f["layouts"]["scanline"]["ns_per_sample"].get<double>() == Approx(30).epsilon(1e-9));
  CHECK(f["layouts"]["hilbert"]["ns_per_sample"].get<double>() == Approx(45).epsilon(1e-9));
  // The memory share is the misses' priced time over the layout's time, and with the sample cost it
  // explains all of it.
  double memory = 0, total = 0;
  for (const auto& r : results)
    if (r["layout"] == "hilbert") {
      memory += 1e-9 * (4 * r["simulated"]["lru"]["L1"]["misses"].get<double>() +
                        90 * r["simulated"]["lru"]["L2"]["misses"].get<double>());
      total += r["time"]["median_s"].get<double>();
    }
  CHECK(f["layouts"]["hilbert"]["memory_share"].get<double>() == Approx(memory / total));
  CHECK(f["layouts"]["hilbert"]["addressing_share"].get<double>() +
            f["layouts"]["hilbert"]["memory_share"].get<double>() ==
        Approx(1.0));
  // Costs priced too high for the times: the sample cost comes out negative and is flagged.
  const nlohmann::json high = cost_model(results, costs_of(4000, 90)).at("calibrated").at("fits")[0];
  CHECK(high["layouts"]["scanline"]["ns_per_sample"].get<double>() < 0);
  CHECK_THAT(high["flags"].dump(), Catch::Contains("negative ns_per_sample of scanline"));
  // A level without its misses in a result leaves that result out.
  nlohmann::json fewer = results;
  fewer[0]["simulated"]["lru"].erase("L2");
  CHECK(cost_model(fewer, costs_of(4, 90))["calibrated"]["fits"][0]["observations"] == 19);
  // No costs, or costs that are not all positive: no calibrated fits, and why.
  CHECK_THAT(cost_model(results)["calibrated"].at("reason").get<std::string>(),
             Catch::Contains("no miss costs"));
  CHECK_THAT(cost_model(results, costs_of(4, 0))["calibrated"].at("reason").get<std::string>(),
             Catch::Contains("not all positive"));
  const nlohmann::json refused = {{"levels", nlohmann::json::array()}, {"reason", "too large"}};
  CHECK(cost_model(results, refused)["calibrated"].at("reason") == "no miss costs: too large");
  CHECK(!cost_model(results)["calibrated"].contains("fits"));
}

TEST_CASE("The fitted cost model flags L1 and L2 misses that move together", "[analysis]") {
  // L2 misses a fixed share of L1's, with little else: their costs cannot be told apart.
  const nlohmann::json together = cost_model(priced_results(4, 90, 0.8, 0.05));
  const auto& fit = together.at("fits")[0].at("fit");
  CHECK(fit.at("l1_l2_partial_correlation").get<double>() > 0.9);
  CHECK_THAT(fit.at("flags").dump(), Catch::Contains("L1 and L2 misses move together"));
  // Varied independently (the data of the exact model above): no such flag.
  const nlohmann::json apart = cost_model(priced_results(4, 90, 0, 1)).at("fits")[0].at("fit");
  CHECK(std::abs(apart.at("l1_l2_partial_correlation").get<double>()) < 0.9);
  CHECK(apart.at("flags").empty());
}

TEST_CASE("Speed against error: full sampling is exact, the reference has no error", "[analysis]") {
  SpeedVsErrorOptions o;
  o.scene = "engine";
  o.width = o.height = 8;
  o.steps = {0.25f, 1.0f};
  o.filters = {Filter::trilinear, Filter::tricubic};
  o.levels = {sim::parse_level_spec("L1=48K:12:64"), sim::parse_level_spec("L2=1M:8:64")};
  const auto j = speed_vs_error(o);
  const auto& sim = j.at("simulator").at("rows");
  REQUIRE(sim.size() == 4);
  CHECK(sim[0]["sample_every"] == 1);
  CHECK(sim[0]["relative_error"]["L1"] == 0.0);
  CHECK(sim[0]["accesses"].get<uint64_t>() > 1000);
  for (const auto& r : sim) CHECK(r["seconds"].get<double>() > 0);
  const auto& ren = j.at("renderer").at("rows");
  REQUIRE(ren.size() == 4);
  for (const auto& r : ren) {
    INFO(r.dump());
    if (r["filter"] == "tricubic" && r["step"] == 0.25) CHECK(r["rmse"] == 0.0);  // the reference itself
    CHECK(r["rmse"].get<double>() >= 0);
    CHECK(r["rmse"].get<double>() < 0.5);
  }
  // Coarser steps take fewer samples.
  CHECK(ren[0]["samples"].get<uint64_t>() > ren[1]["samples"].get<uint64_t>());
}

TEST_CASE("The calibrated model also fits the last level's misses priced at each volume's own chased cost",
          "[analysis]") {
  // Half the results on a 4 MB volume whose L2 misses cost 20 ns, half on an 8 MB one at 110 ns.
  nlohmann::json results = priced_results(4, 20, 0.8, 1);
  const uint64_t small = uint64_t{4} << 20, large = uint64_t{8} << 20;
  for (size_t i = 0; i < results.size(); ++i) {
    auto& r = results[i];
    const bool big = i % 4 >= 2;
    r["volume_memory"] = {{"bytes", big ? large : small}, {"huge_page_bytes", nullptr}};
    if (big)
      r["time"]["median_s"] = r["time"]["median_s"].get<double>() +
                              1e-9 * 90 * r["simulated"]["lru"]["L2"]["misses"].get<double>();
  }
  nlohmann::json costs = costs_of(4, 110);  // the largest volume's cost, as the levels give it
  costs["last_level_by_data"] = {{{"data_bytes", small}, {"ns_per_miss", 20.0}},
                                 {{"data_bytes", large}, {"ns_per_miss", 110.0}}};
  const auto c = cost_model(results, costs).at("calibrated");
  const auto& b = c.at("by_volume_size");
  CHECK(b.at("priced_by_volume_size") == 20);
  CHECK(b.at("last_level_ns_per_miss_by_data_bytes").at(std::to_string(small)) == 20.0);
  CHECK(b.at("lost_in_time_data_bytes").empty());  // no pause tests taken
  CHECK(b.at("same_as_fits") == false);            // the 4 MB volume has its own price
  const auto& f = b.at("fits")[0];
  CHECK(f.at("r2").get<double>() == Approx(1.0));
  CHECK(f["layouts"]["scanline"]["ns_per_sample"].get<double>() == Approx(30).epsilon(1e-9));
  CHECK(f["layouts"]["hilbert"]["ns_per_sample"].get<double>() == Approx(45).epsilon(1e-9));
  // The main fits price every result's L2 misses at the one cost, 110 ns: these results fit them worse.
  const auto& g = c.at("fits")[0];
  CHECK(g.at("r2").get<double>() < 0.999);
  CHECK(std::abs(g["layouts"]["scanline"]["ns_per_sample"].get<double>() - 30) > 0.5);
  // Without chases by size there is no second fit; a result whose size was not chased takes the
  // levels' cost there; malformed sizes leave the second fit out.
  CHECK_FALSE(cost_model(results, costs_of(4, 110)).at("calibrated").contains("by_volume_size"));
  nlohmann::json odd = results;
  odd[0]["volume_memory"]["bytes"] = 12345;
  CHECK(cost_model(odd, costs).at("calibrated").at("by_volume_size").at("priced_by_volume_size") == 19);
  // The sizes whose pause test lost lines in time are named; held ones and malformed ones are not.
  nlohmann::json paused = costs;
  paused["last_level_by_data"][0]["paused"] = {{"lost_in_time", false}, {"ratio", 1.1}};
  paused["last_level_by_data"][1]["paused"] = {{"lost_in_time", true}, {"ratio", 3.2}};
  CHECK(cost_model(results, paused).at("calibrated").at("by_volume_size").at("lost_in_time_data_bytes") ==
        nlohmann::json::array({large}));
  paused["last_level_by_data"][1]["paused"]["lost_in_time"] = "yes";
  CHECK(cost_model(results, paused)["calibrated"]["by_volume_size"]["lost_in_time_data_bytes"].empty());
  // Every volume priced at the last level's own cost (each under 4x it, chased past it): the same fits.
  nlohmann::json within = costs;
  within["last_level_by_data"][0]["ns_per_miss"] = 110.0;
  const auto w = cost_model(results, within).at("calibrated");
  CHECK(w.at("by_volume_size").at("same_as_fits") == true);
  CHECK(w["by_volume_size"]["fits"][0]["r2"] == w["fits"][0]["r2"]);
  nlohmann::json bad = costs;
  bad["last_level_by_data"][0]["ns_per_miss"] = -1.0;
  CHECK_FALSE(cost_model(results, bad).at("calibrated").contains("by_volume_size"));
}

TEST_CASE("The calibrated model also prices the misses at the overlapped chases' floors", "[analysis]") {
  // The times made with 4 and 90 ns a miss; the floors a tenth of that.
  const nlohmann::json results = priced_results(4, 90, 0, 1);
  nlohmann::json costs = costs_of(4, 90);
  costs["levels"][0]["overlapped_ns_per_miss"] = 0.4;
  costs["levels"][1]["overlapped_ns_per_miss"] = 9.0;
  const auto c = cost_model(results, costs).at("calibrated");
  const auto& o = c.at("overlapped");
  CHECK(o.at("ns_per_miss").at("L1") == 0.4);
  CHECK(o.at("ns_per_miss").at("L2") == 9.0);
  CHECK_THAT(o.at("memory_share_is").get<std::string>(), Catch::Contains("at least"));
  REQUIRE(o.at("fits").size() == 1);
  const auto &lo = o["fits"][0]["layouts"]["hilbert"], &hi = c["fits"][0]["layouts"]["hilbert"];
  // The same misses at a tenth of the price: a tenth of the memory share, and the samples take the rest.
  CHECK(lo["memory_share"].get<double>() == Approx(hi["memory_share"].get<double>() / 10));
  CHECK(lo["ns_per_sample"].get<double>() > hi["ns_per_sample"].get<double>());
  // Times made at the dependent costs fit worse at the floors.
  CHECK(o["fits"][0]["r2"].get<double>() < c["fits"][0]["r2"].get<double>());
  // A report from before the overlapped chases, or a floor that is not positive: no such fits, and why.
  CHECK_THAT(cost_model(results, costs_of(4, 90))["calibrated"]["overlapped"].at("reason").get<std::string>(),
             Catch::Contains("before they were taken"));
  costs["levels"][1]["overlapped_ns_per_miss"] = -0.1;
  const auto bad = cost_model(results, costs)["calibrated"]["overlapped"];
  CHECK_THAT(bad.at("reason").get<std::string>(), Catch::Contains("not all positive"));
  CHECK_FALSE(bad.contains("fits"));
}

TEST_CASE("The bounded model fits each level's miss cost within the chases' bracket", "[analysis]") {
  // Times made with 2 ns an L1 miss and 40 ns an L2 miss, inside the bracket [0.4, 4] and [9, 90].
  nlohmann::json results = priced_results(2, 40, 0, 1);
  nlohmann::json costs = costs_of(4, 90);
  costs["levels"][0]["overlapped_ns_per_miss"] = 0.4;
  costs["levels"][1]["overlapped_ns_per_miss"] = 9.0;
  const auto c = cost_model(results, costs).at("calibrated");
  const auto& b = c.at("bounded");
  REQUIRE(b.at("fits").size() == 1);
  const auto& f = b["fits"][0];
  CHECK(f.at("observations") == 20);
  CHECK(f.at("ns_per_miss").at("L1").get<double>() == Approx(2).epsilon(1e-6));
  CHECK(f["ns_per_miss"].at("L2").get<double>() == Approx(40).epsilon(1e-6));
  CHECK(f.at("at").at("L1") == "between");
  CHECK(f["at"].at("L2") == "between");
  CHECK(f.at("r2").get<double>() == Approx(1.0));
  // Both ends of the bracket fit these exact times worse, so the fit is determined.
  CHECK(f.at("r2_at_floors").get<double>() < 1.0);
  CHECK(f.at("r2_at_dependent").get<double>() < 1.0);
  CHECK(f.at("flags").empty());
  CHECK(f["layouts"]["scanline"]["ns_per_sample"].get<double>() == Approx(30).epsilon(1e-6));
  CHECK(f["layouts"]["hilbert"]["ns_per_sample"].get<double>() == Approx(45).epsilon(1e-6));
  // A bracket that leaves out the true L1 cost: the fit holds L1 at its nearest bound and prices the
  // rest; it fits no better than the truth would, and no worse than either end of the bracket.
  costs["levels"][0]["ns_per_miss"] = 1.5;
  const auto tight = cost_model(results, costs).at("calibrated");
  const auto& t = tight.at("bounded").at("fits")[0];
  CHECK(t.at("at").at("L1") == "dependent");
  CHECK(t["ns_per_miss"].at("L1") == 1.5);
  CHECK(t.at("r2").get<double>() < 1.0);
  CHECK(t["r2"].get<double>() >= tight.at("fits")[0].at("r2").get<double>() - 1e-12);
  CHECK(t["r2"].get<double>() >= tight.at("overlapped").at("fits")[0].at("r2").get<double>() - 1e-12);
  // Above the bracket's top the costs stay at the dependent ends; below its floor, at the floors.
  const auto at_ends = [&](double l1, double l2) {
    return cost_model(priced_results(l1, l2, 0, 1), costs)
        .at("calibrated")
        .at("bounded")
        .at("fits")[0]
        .at("at");
  };
  CHECK(at_ends(10, 300) == nlohmann::json({{"L1", "dependent"}, {"L2", "dependent"}}));
  CHECK(at_ends(0.1, 1) == nlohmann::json({{"L1", "floor"}, {"L2", "floor"}}));
  // With noise on the times, any bracket: the bounded fit is at least as good as both ends of it (each
  // is one of the fits it chooses from), and its costs lie within the bracket.
  SplitMix64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    nlohmann::json noisy = priced_results(1 + 3 * rng.uniform(), 20 + 100 * rng.uniform(), 0, 1);
    for (auto& r : noisy)
      r["time"]["median_s"] = r["time"]["median_s"].get<double>() * (0.9 + 0.2 * rng.uniform());
    nlohmann::json k = costs_of(0.5 + 4 * rng.uniform(), 30 + 90 * rng.uniform());
    k["levels"][0]["overlapped_ns_per_miss"] = 0.1 + 0.4 * rng.uniform();
    k["levels"][1]["overlapped_ns_per_miss"] = 2 + 20 * rng.uniform();
    const auto m = cost_model(noisy, k).at("calibrated");
    const auto& g = m.at("bounded").at("fits")[0];
    INFO("trial " << trial);
    CHECK(g.at("r2").get<double>() >= m.at("fits")[0].at("r2").get<double>() - 1e-9);
    CHECK(g["r2"].get<double>() >= m.at("overlapped").at("fits")[0].at("r2").get<double>() - 1e-9);
    for (size_t i = 0; i < 2; ++i) {
      const std::string level = i ? "L2" : "L1";
      const double c = g.at("ns_per_miss").at(level).get<double>();
      CHECK(c >= k["levels"][i]["overlapped_ns_per_miss"].get<double>() * (1 - 1e-9));
      CHECK(c <= k["levels"][i]["ns_per_miss"].get<double>() * (1 + 1e-9));
    }
  }
  // Times with 5% noise and a bracket so narrow that its ends fit them alike: flagged as weakly
  // determined; the same times with the wide bracket are not.
  nlohmann::json noisy = results;
  for (auto& r : noisy)
    r["time"]["median_s"] = r["time"]["median_s"].get<double>() * (0.95 + 0.1 * rng.uniform());
  nlohmann::json narrow = costs_of(2.02, 40.4);
  narrow["levels"][0]["overlapped_ns_per_miss"] = 1.98;
  narrow["levels"][1]["overlapped_ns_per_miss"] = 39.6;
  const auto w = cost_model(noisy, narrow).at("calibrated").at("bounded").at("fits")[0];
  REQUIRE(w.at("flags").size() == 1);
  CHECK_THAT(w["flags"][0].get<std::string>(),
             Catch::StartsWith("weakly determined: R^2 ") && Catch::Contains("within the results' noise"));
  nlohmann::json wide = narrow;
  wide["levels"][0]["ns_per_miss"] = 400.0;  // an L1 miss priced far too high at the dependent end
  const auto d = cost_model(noisy, wide).at("calibrated").at("bounded").at("fits")[0];
  CHECK(d.at("flags").empty());
  // Without floors there is no bracket, and no bounded model.
  CHECK_FALSE(cost_model(results, costs_of(4, 90)).at("calibrated").contains("bounded"));
}
