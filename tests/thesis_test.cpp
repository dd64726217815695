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

TEST_CASE(
    "Each claim states its test, and its verdict tells holds, in direction only and does not hold apart",
    "[thesis]") {
  // Scanline at `gap` times the curves at every size but the largest, where it is `large` times.
  const auto scanline_rows = [](double gap, double large) {
    nlohmann::json rows = nlohmann::json::array();
    for (uint64_t size : {1024u, 8192u, 524288u}) {
      rows.push_back(row("brain", "scanline", "straight", size, size == 524288 ? large : gap));
      rows.push_back(row("brain", "morton", "straight", size, 1.0));
      rows.push_back(row("brain", "hilbert", "straight", size, 1.0));
    }
    return rows;
  };
  const nlohmann::json speed = {{"thesis_code", {{"ratio", 46.5}}}, {"raycurve", {{"ratio", 3.5}}}};
  const auto in_band = thesis_claims(scanline_rows(2.5, 1.6), speed);
  for (const auto& c : in_band) {
    INFO(c.dump());
    CHECK(c.at("test").is_string());
    CHECK(!c.at("test").get<std::string>().empty());
    if (c.at("verdict").is_null())
      CHECK(c.at("holds").is_null());
    else
      CHECK(c.at("holds") == (c.at("verdict") == "holds"));
  }
  CHECK(claim(in_band, "scanline_2_3x")["verdict"] == "holds");
  CHECK(claim(in_band, "gap_narrows_large")["verdict"] == "holds");
  // The thesis's index code 46x Z's: slower, as it says, but far outside 2-3x.
  CHECK(claim(in_band, "hilbert_index_2_5x")["verdict"] == "direction_only");
  CHECK(claim(in_band, "hilbert_index_2_5x")["holds"] == false);
  CHECK(claim(in_band, "bent_fewest")["verdict"].is_null());
  const auto above = thesis_claims(scanline_rows(3.66, 1.12), speed);
  CHECK(claim(above, "scanline_2_3x")["verdict"] == "direction_only");
  CHECK(claim(above, "gap_narrows_large")["verdict"] == "direction_only");  // narrower, but only 1.12x
  const auto reversed = thesis_claims(scanline_rows(0.8, 0.9), {{"thesis_code", {{"ratio", 0.5}}}});
  CHECK(claim(reversed, "scanline_2_3x")["verdict"] == "does_not_hold");
  CHECK(claim(reversed, "hilbert_index_2_5x")["verdict"] == "does_not_hold");
  CHECK(claim(thesis_claims(scanline_rows(2.5, 2.5), speed), "gap_narrows_large")["verdict"] ==
        "does_not_hold");  // no narrower at the largest cache

  // Random rays fewer misses than straight in 1 of 5 configurations, though their pooled median is
  // higher: the count decides, and the report says so with both.
  nlohmann::json rays = nlohmann::json::array();
  const double straight[] = {1, 2, 3, 4, 5}, scatter[] = {0.9, 1.9, 4.5, 3.9, 4.9};
  for (int i = 0; i < 5; ++i) {
    const uint64_t size = 1024u << i;
    rays.push_back(row("engine", "morton", "straight", size, straight[i]));
    rays.push_back(row("engine", "morton", "scatter", size, scatter[i]));
    rays.push_back(row("engine", "morton", "bent", size, 0.5 * straight[i]));
  }
  const auto r = claim(thesis_claims(rays, speed), "random_more_misses");
  INFO(r.dump());
  CHECK(r["verdict"] == "does_not_hold");
  CHECK(r["by_count"] == "does_not_hold");
  CHECK(r["by_median"] == "holds");
  CHECK(r["count_and_median_agree"] == false);
  CHECK(r["decided_by"] == "count");
  CHECK(r["decided_by_why"].get<std::string>().find("configuration by configuration") != std::string::npos);
  CHECK(r["measured"]["fraction_scatter_more"].get<double>() == Approx(0.2));
  CHECK(r["measured"]["median_scatter_to_straight"].get<double>() == Approx(3.9 / 3.0));
  const auto b = claim(thesis_claims(rays, speed), "bent_fewest");
  CHECK(b["verdict"] == "holds");
  CHECK(b["count_and_median_agree"] == true);
}

TEST_CASE("The density study runs each spacing, then each ray model parameter beside its spacing's rows",
          "[thesis][study]") {
  ThesisOptions o;
  o.scenes = {"engine"};
  o.layouts = {LayoutKind::morton, LayoutKind::hilbert};
  o.filters = {Filter::nearest};
  o.cameras = {4};
  o.sweep = "sizes=1K..4K,ways=1,2,line=16";
  o.threads = 2;
  StudyOptions st;
  st.spacings = {24, 12};
  st.bend_degrees = {0.5f, 3};  // 0.5: the base angle, the spacing's own setting
  st.scatter_every = {2};
  st.model_spacing = 12;
  const ThesisOutcome out = run_thesis_study(o, st);
  CHECK_FALSE(out.partial);
  const nlohmann::json& study = out.thesis.at("study");
  const nlohmann::json& settings = study.at("settings");
  REQUIRE(settings.size() == 4);  // two spacings, bend 3, scatter 2
  CHECK(settings[0]["varies"] == "spacing");
  CHECK(settings[1]["spacing"] == 12.0);
  CHECK(settings[2]["varies"] == "bend_degrees");
  CHECK(settings[2]["rays"] == nlohmann::json::array({"bent"}));
  CHECK(settings[2]["rows_from"] == 1);
  CHECK(settings[3]["scatter_every"] == 2);
  for (const auto& x : settings) CHECK(x["seconds"].get<double>() >= 0);
  // Images of ceil(diagonal / spacing): engine's diagonal is 192 voxels.
  CHECK(settings[0]["images"]["engine"] == nlohmann::json::array({8, 8}));
  CHECK(settings[1]["images"]["engine"] == nlohmann::json::array({16, 16}));
  // Each spacing's rows are the plain sweep's at that spacing.
  o.spacing = 12;
  const ThesisOutcome plain = run_thesis(o);
  CHECK(settings[1]["rows"] == plain.thesis.at("rows"));
  // The reference setting (no spacing 1 here: the densest) is the report's thesis section.
  CHECK(study["reference_setting"] == 1);
  CHECK(out.thesis.at("rows") == plain.thesis.at("rows"));
  CHECK(out.thesis.at("ray_spacing") == 12.0);
  // A model setting's rows are the bent rays at its angle alone, as a plain sweep at that angle gives.
  ThesisOptions bent = o;
  bent.rays = {RayModel::bent};
  bent.bend_degrees = 3;
  CHECK(settings[2]["rows"] == run_thesis(bent).thesis.at("rows"));
  CHECK(settings[2]["bend_degrees"] == 3.0);
  // The summary: per claim, a verdict at every point, the base angle's being the spacing's setting.
  const nlohmann::json& claims = study.at("claims");
  REQUIRE(claims.size() == 9);
  for (const auto& c : claims) {
    INFO(c.dump());
    REQUIRE(c["verdicts"].size() == 5);  // s=24, s=12, bend 0.5, bend 3, k=2
    CHECK(c["verdicts"][2]["setting"] == 1);
    CHECK(c["verdicts"][2]["value"] == 0.5);
    CHECK(c["verdicts"][3]["setting"] == 2);
    for (size_t i = 0; i < 5; ++i)
      CHECK(c["verdicts"][i]["verdict"] ==
            settings[c["verdicts"][i]["setting"].get<size_t>()]["claims"][&c - &claims[0]]["verdict"]);
    CHECK(c["holds_at_none"] == c["holds_at"].empty());
    if (c["holds_at"].empty())
      CHECK_THAT(c["note"].get<std::string>(),
                 Catch::Contains("holds at none of the 5 settings tried (spacing 24"));
  }

  // Settings that cannot run, named as the command line names them.
  const auto refused = [&](StudyOptions bad, ThesisOptions base, const char* says) {
    INFO(says);
    CHECK_THROWS_WITH(run_thesis_study(base, bad), Catch::Contains(says));
  };
  StudyOptions bad = st;
  bad.spacings = {0};
  refused(bad, o, "--spacings: 0 is not a positive");
  bad.spacings = {std::nanf("")};
  refused(bad, o, "--spacings: nan is not a positive");
  bad.spacings = {500};
  refused(bad, o, "--spacings: 500 leaves at most one ray across engine");
  bad.spacings = {24, 12, 24};
  refused(bad, o, "--spacings: 24 is given twice");
  bad = st;
  bad.model_spacing = 3;
  refused(bad, o, "--spacing: 3, where the ray models' parameters vary, is not one of the --spacings");
  bad = st;
  bad.bend_degrees = {-1};
  refused(bad, o, "--bend-degrees: -1 is not an angle");
  ThesisOptions straight = o;
  straight.rays = {RayModel::straight, RayModel::scatter};
  refused(st, straight, "--bend-degrees: the study's rays (--rays) have no bent rays");
  ThesisOptions sized = o;
  sized.width = sized.height = 8;
  refused(st, sized, "--image: not with --study");
  ThesisOptions sharded = o;
  sharded.shards = 2;
  refused(st, sharded, "--shard: not with --study");
  bad = st;
  bad.spacings.clear();
  refused(bad, o, "--spacings: the study needs at least one");
}

TEST_CASE("An interrupted study keeps the settings it finished and says it is partial", "[thesis][study]") {
  ThesisOptions o;
  o.scenes = {"engine"};
  o.layouts = {LayoutKind::scanline};
  o.filters = {Filter::nearest};
  o.rays = {RayModel::straight};
  o.cameras = {0};
  o.sweep = "sizes=1K,ways=1,line=16";
  o.threads = 1;
  StudyOptions st;
  st.spacings = {48, 24, 12};
  st.bend_degrees.clear();
  st.scatter_every.clear();
  std::atomic<bool> stop{false};
  ThesisProgress p;
  p.interrupted = &stop;
  size_t calls = 0, last_total = 0;
  p.update = [&](size_t done, size_t total) {
    ++calls;
    last_total = total;
    CHECK(done <= total);
    if (done >= 2) stop = true;  // during the second setting's one job: the third never starts
  };
  const ThesisOutcome out = run_thesis_study(o, st, p);
  CHECK(last_total == 3);
  CHECK(calls == 2);
  CHECK(out.partial);
  REQUIRE(out.thesis.at("study").at("settings").size() == 2);
  for (const auto& c : out.thesis.at("study").at("claims")) CHECK(c["verdicts"].size() == 2);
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
