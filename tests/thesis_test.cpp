#include "raycurve/thesis.hpp"

#include <atomic>

#include <catch2/catch.hpp>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/hierarchy.hpp"
#include "raycurve/volume_io.hpp"

using namespace raycurve;

namespace {

nlohmann::json row(const char* volume, const char* layout, const char* rays, uint64_t size, double mpfa) {
  return {{"volume", volume},
          {"layout", layout},
          {"filter", "trilinear"},
          {"rays", rays},
          {"cache_bytes", size},
          {"ways", 1},
          {"misses_per_filter_application", mpfa}};
}

const nlohmann::json& claim(const nlohmann::json& claims, const std::string& id) {
  for (const auto& c : claims)
    if (c["id"] == id) return c;
  FAIL("no claim " << id);
  return claims[0];
}

}  // namespace

TEST_CASE("The thesis sweep's rows equal simulating each configuration alone", "[thesis]") {
  ThesisOptions o;
  o.scenes = {"engine"};
  o.layouts = {LayoutKind::scanline, LayoutKind::hilbert};
  o.filters = {Filter::trilinear};
  o.rays = {RayModel::straight, RayModel::scatter};
  o.cameras = {3};
  o.width = o.height = 6;
  o.sweep = "sizes=1K..4K,ways=1,2,line=16";
  o.threads = 2;
  const ThesisOutcome out = run_thesis(o);
  CHECK_FALSE(out.partial);
  CHECK(out.thesis.at("traced_loads") == "voxels");  // the thesis's model, said in the report
  const auto& rows = out.thesis.at("rows");
  REQUIRE(rows.size() == 2 * 2 * 6);
  // Check one experiment's rows against a hierarchy per configuration.
  const ScalarField f = load_scene("engine");
  const Volume<float, HilbertLayout> vol(f, HilbertLayout(f.dims));
  RenderOptions ro;
  ro.filter = Filter::trilinear;
  ro.gradient = GradientMode::central;
  ro.rays = RayModel::scatter;
  ro.camera = 3;
  ro.width = ro.height = 6;
  ro.step = 1.0f;
  int checked = 0;
  for (const auto& r : rows) {
    if (r["layout"] != "hilbert" || r["rays"] != "scatter") continue;
    const std::string spec = "c=" + std::to_string(r["cache_bytes"].get<uint64_t>()) + ":" +
                             std::to_string(r["ways"].get<int>()) + ":16";
    sim::HierarchyOptions ho;
    ho.classify_misses = false;
    sim::Hierarchy h({sim::parse_level_spec(spec)}, ho);
    const RenderResult rr =
        render_volume(vol, ro, TransferFunction::for_scene("engine"), trace_into(&h, TraceScope::voxels));
    INFO(spec);
    CHECK(r["misses"].get<uint64_t>() == h.stats(0).misses);
    CHECK(r["filter_applications"].get<uint64_t>() == rr.stats.filter_applications);
    ++checked;
  }
  CHECK(checked == 6);
  CHECK(out.thesis.at("claims").size() == 9);
  o.sweep = "sizes=1K..,ways=1";
  CHECK_THROWS_AS(run_thesis(o), sim::SpecError);
}

TEST_CASE("Thesis claims are judged from the rows, both ways", "[thesis]") {
  nlohmann::json rows = nlohmann::json::array();
  // Scanline 2.5x the curves everywhere but 1.5x at the largest; Z below Hilbert at small sizes.
  for (uint64_t size : {1024u, 8192u, 524288u}) {
    const double curves = 1.0 / double(size / 1024 + 1);
    const double gap = size == 524288 ? 1.5 : 2.5;
    rows.push_back(row("engine", "scanline", "straight", size, gap * curves));
    rows.push_back(row("engine", "morton", "straight", size, curves * (size < 65536 ? 0.9 : 1.1)));
    rows.push_back(row("engine", "hilbert", "straight", size, curves * (size < 65536 ? 1.1 : 0.9)));
    const double z = size < 65536 ? 0.97 : 1.03, h = size < 65536 ? 1.03 : 0.97;  // curves nearly alike
    rows.push_back(row("engine", "morton", "bent", size, 0.5 * curves * z));
    rows.push_back(row("engine", "hilbert", "bent", size, 0.5 * curves * h));
    rows.push_back(row("engine", "morton", "scatter", size, 3 * curves * z * (size == 524288 ? 4 : 1)));
    rows.push_back(row("engine", "hilbert", "scatter", size, 3 * curves * h * (size == 524288 ? 4 : 1)));
  }
  const nlohmann::json speed = {{"thesis_code", {{"ratio", 2.4}}}, {"raycurve", {{"ratio", 3.5}}}};
  const auto claims = thesis_claims(rows, speed);
  // Rows lacking a field or of another type (a report edited by hand) are left out: the same claims.
  nlohmann::json with_bad = rows;
  for (const char* drop : {"volume", "layout", "cache_bytes", "ways", "misses_per_filter_application"}) {
    nlohmann::json r = row("engine", "scanline", "straight", 1024, 100.0);
    r.erase(drop);
    with_bad.push_back(r);
  }
  nlohmann::json r = row("engine", "scanline", "straight", 1024, 100.0);
  r["ways"] = "one";
  with_bad.push_back(r);
  r = row("engine", "scanline", "straight", 1024, 100.0);
  r["cache_bytes"] = -1024;
  with_bad.push_back(r);
  CHECK(thesis_claims(with_bad, speed) == claims);
  // An index speed without its ratio is not measured, rather than read.
  CHECK(claim(thesis_claims(rows, {{"thesis_code", {{"note", "failed"}}}}), "hilbert_index_2_5x")["holds"]
            .is_null());
  CHECK(claim(claims, "scanline_2_3x")["holds"] == true);
  CHECK(claim(claims, "gap_narrows_large")["holds"] == true);
  CHECK(claim(claims, "z_beats_hilbert_small")["holds"] == true);
  CHECK(claim(claims, "hilbert_pays_large")["holds"] == true);
  CHECK(claim(claims, "bent_fewest")["holds"] == true);
  CHECK(claim(claims, "random_more_misses")["holds"] == true);
  CHECK(claim(claims, "random_curves_alike")["holds"] == true);
  CHECK(claim(claims, "random_little_gain")["holds"] == true);
  CHECK(claim(claims, "hilbert_index_2_5x")["holds"] == true);
  CHECK(claim(claims, "scanline_2_3x")["measured"]["median_ratio_scanline_to_curves"].get<double>() ==
        Approx(2.5));

  // The opposite world: Hilbert wins small, bent worst, index speed far off.
  nlohmann::json flipped = nlohmann::json::array();
  for (auto r : rows) {
    if (r["layout"] == "morton")
      r["layout"] = "hilbert";
    else if (r["layout"] == "hilbert")
      r["layout"] = "morton";
    if (r["rays"] == "bent") r["misses_per_filter_application"] = 100.0;
    flipped.push_back(r);
  }
  const auto f = thesis_claims(flipped, {{"thesis_code", {{"ratio", 86.0}}}, {"raycurve", {{"ratio", 3.5}}}});
  CHECK(claim(f, "z_beats_hilbert_small")["holds"] == false);
  CHECK(claim(f, "hilbert_pays_large")["holds"] == false);
  CHECK(claim(f, "bent_fewest")["holds"] == false);
  CHECK(claim(f, "hilbert_index_2_5x")["holds"] == false);

  // No rows: every row-based claim says it could not be judged.
  const auto none = thesis_claims(nlohmann::json::array(), nullptr);
  for (const auto& c : none) {
    INFO(c.dump());
    CHECK(c["holds"].is_null());
    CHECK(c.contains("reason"));
  }
}

TEST_CASE("Index speed is measured for both pairs of encoders", "[thesis]") {
  const auto s = index_speed();
  for (const char* pair : {"thesis_code", "raycurve"}) {
    INFO(pair);
    CHECK(s[pair]["hilbert_ns"].get<double>() > 0);
    CHECK(s[pair]["z_ns"].get<double>() > 0);
    CHECK(s[pair]["ratio"].get<double>() ==
          Approx(s[pair]["hilbert_ns"].get<double>() / s[pair]["z_ns"].get<double>()));
  }
}

TEST_CASE("The thesis sweep is deterministic: same rows for one thread, two threads, and a rerun",
          "[thesis][determinism]") {
  ThesisOptions o;
  o.scenes = {"vessels"};
  o.layouts = {LayoutKind::morton, LayoutKind::bricked};
  o.filters = {Filter::nearest, Filter::trilinear};
  o.rays = {RayModel::scatter, RayModel::bent};
  o.cameras = {1, 9};
  o.width = o.height = 5;
  o.sweep = "sizes=1K..8K,ways=1,4,line=16";
  o.threads = 1;
  const auto one = run_thesis(o).thesis.at("rows");
  o.threads = 2;
  const auto two = run_thesis(o).thesis.at("rows");
  const auto again = run_thesis(o).thesis.at("rows");
  o.threads = 3;  // more threads than the jobs of one layout leave to the last
  const auto three = run_thesis(o).thesis.at("rows");
  REQUIRE(one.size() == 2 * 2 * 2 * 8);
  CHECK(one == two);
  CHECK(two == again);
  CHECK(two == three);
  // The rows come in the order of the experiments (layout, filter, rays), whatever order the jobs ran in
  // (the dearest filters of each layout first).
  for (size_t k = 0; k < one.size(); ++k) {
    const size_t job = k / 8;
    INFO("row " << k);
    CHECK(one[k]["layout"] == (job < 4 ? "morton" : "bricked"));
    CHECK(one[k]["filter"] == ((job / 2) % 2 == 0 ? "nearest" : "trilinear"));
    CHECK(one[k]["rays"] == (job % 2 == 0 ? "scatter" : "bent"));
  }
}

TEST_CASE("An interrupted thesis sweep keeps the jobs it finished, in order, and says it is partial",
          "[thesis]") {
  ThesisOptions o;
  o.scenes = {"vessels"};
  o.layouts = {LayoutKind::scanline, LayoutKind::hilbert};
  o.filters = {Filter::nearest, Filter::trilinear};
  o.rays = {RayModel::straight, RayModel::bent};  // 4 jobs, each rendered once for both layouts
  o.cameras = {2};
  o.width = o.height = 4;
  o.sweep = "sizes=1K..4K,ways=1,2,line=16";
  o.threads = 2;
  const nlohmann::json whole = run_thesis(o).thesis.at("rows");
  REQUIRE(whole.size() == 2 * 4 * 6);
  std::atomic<bool> stop{false};
  ThesisProgress p;
  p.interrupted = &stop;
  p.update = [&](size_t done, size_t) {
    if (done >= 1) stop = true;
  };
  const ThesisOutcome cut = run_thesis(o, p);
  CHECK(cut.partial);
  const nlohmann::json& rows = cut.thesis.at("rows");
  REQUIRE(rows.size() % 6 == 0);
  CHECK(rows.size() >= 6);
  CHECK(rows.size() <= 2 * 2 * 6);  // at most the two jobs running when it stopped, for both layouts
  // Each finished job's rows are the whole run's rows of that job, and they keep the jobs' order.
  size_t from = 0;
  for (size_t k = 0; k < rows.size(); k += 6) {
    while (from < whole.size() && whole[from] != rows[k]) from += 6;
    REQUIRE(from < whole.size());
    for (size_t r = 0; r < 6; ++r) CHECK(rows[k + r] == whole[from + r]);
    from += 6;
  }
}
