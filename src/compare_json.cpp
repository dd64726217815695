#include "raycurve/compare_json.hpp"

#include <optional>

namespace raycurve {

namespace {

nlohmann::json optional(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
}

// A text, or null where it is empty.
nlohmann::json text_or_null(const std::string& s) {
  return s.empty() ? nlohmann::json() : nlohmann::json(s);
}

// "compared", or "not compared: " and why.
nlohmann::json compared(const std::string& why) {
  return why.empty() ? nlohmann::json("compared") : nlohmann::json("not compared: " + why);
}

nlohmann::json differences(const std::vector<ContextDifference>& list) {
  nlohmann::json out = nlohmann::json::array();
  for (const ContextDifference& d : list) out.push_back({{"field", d.field}, {"a", d.a}, {"b", d.b}});
  return out;
}

nlohmann::json rows_json(const std::vector<ComparisonRow>& rows) {
  nlohmann::json out = nlohmann::json::array();
  for (const ComparisonRow& r : rows) {
    nlohmann::json m = nlohmann::json::object();
    for (const auto& [name, ma, mb] : r.misses) m[name] = {{"a", ma}, {"b", mb}};
    nlohmann::json measured = nlohmann::json::object();
    for (const ComparisonRow::Measured& x : r.measured)
      measured[x.key] = {{"a", x.a}, {"b", x.b}, {"ratio", x.ratio}, {"noise", x.noise}, {"moved", x.moved}};
    out.push_back({{"experiment", r.key},
                   {"time_a_s", r.time_a},
                   {"time_b_s", r.time_b},
                   {"ratio", r.ratio},
                   {"noise", r.noise},
                   {"slower", r.slower},
                   {"faster", r.faster},
                   {"misses", m},
                   {"misses_worse", r.misses_worse},
                   {"misses_better", r.misses_better},
                   {"measured", measured},
                   {"memory_ratio", r.memory_ratio > 0 ? nlohmann::json(r.memory_ratio) : nlohmann::json()},
                   {"memory_floor_ratio",
                    r.memory_floor_ratio > 0 ? nlohmann::json(r.memory_floor_ratio) : nlohmann::json()},
                   {"memory_differs", r.memory_differs}});
  }
  return out;
}

nlohmann::json memory_json(const std::vector<MemoryReading>& memory) {
  const auto range = [](const LatencyRange& r) -> nlohmann::json {
    if (!r.present) return nullptr;
    return {{"a_ns_min", r.a_min}, {"a_ns_max", r.a_max}, {"b_ns_min", r.b_min},
            {"b_ns_max", r.b_max}, {"ratio", r.ratio},    {"differs", r.differs}};
  };
  const auto paused = [](const PauseVerdict& p) -> nlohmann::json {
    if (!p.present) return nullptr;
    return {{"lost_in_time", p.lost_in_time}, {"ratio", p.ratio}};
  };
  nlohmann::json out = nlohmann::json::array();
  for (const MemoryReading& m : memory)
    out.push_back({{"bytes", m.bytes},
                   {"dependent", range(m.dependent)},
                   {"floor", range(m.floor)},
                   {"paused", {{"a", paused(m.paused_a)}, {"b", paused(m.paused_b)}}},
                   {"differs", m.differs()}});
  return out;
}

nlohmann::json study_json(const StudyComparison& study) {
  nlohmann::json rows = nlohmann::json::array();
  for (const StudyRow& r : study.rows)
    rows.push_back({{"part", r.part},
                    {"row", r.key},
                    {"reading", r.reading},
                    {"a", r.a},
                    {"b", r.b},
                    {"ratio", r.ratio},
                    {"noise", optional(r.noise)},
                    {"moved", r.moved},
                    {"error_a", r.error_a},
                    {"error_b", r.error_b},
                    {"error_differs", r.error_differs},
                    {"same_work", r.same_work},
                    {"same_levels", r.same_levels}});
  return {{"simulator", compared(study.simulator)},
          {"renderer", compared(study.renderer)},
          {"rows", rows},
          {"only_a", study.only_a},
          {"only_b", study.only_b}};
}

// Null where neither report has a thesis sweep.
nlohmann::json thesis_json(const ThesisComparison& t) {
  if (t.why == "neither report has one") return nullptr;
  nlohmann::json cells = nlohmann::json::array(), changed = nlohmann::json::array(),
                 claims = nlohmann::json::array();
  for (const auto& x : t.cells)
    cells.push_back({{"layout", x.layout},
                     {"cache_bytes", x.cache_bytes},
                     {"rows", x.rows},
                     {"median_ratio", x.median},
                     {"min_ratio", x.min},
                     {"max_ratio", x.max}});
  for (const auto& x : t.changed)
    changed.push_back({{"row", x.key}, {"misses_a", x.misses_a}, {"misses_b", x.misses_b}});
  for (const auto& x : t.claims) claims.push_back({{"id", x.id}, {"claim", x.claim}, {"a", x.a}, {"b", x.b}});
  return {{"compared", compared(t.why)},
          {"settings_differ", differences(t.settings)},
          {"matched", t.matched},
          {"only_a", t.only_a},
          {"only_b", t.only_b},
          {"more_misses", t.more_misses},
          {"fewer_misses", t.fewer_misses},
          {"by_layout_and_size", cells},
          {"changed", changed},
          {"claims", claims},
          {"worse", t.worse()}};
}

// Null where neither report has a cost model.
nlohmann::json cost_model_json(const CostModelComparison& m) {
  if (m.why == "neither report has one") return nullptr;
  nlohmann::json fits = nlohmann::json::array(), costs = nlohmann::json::array();
  for (const auto& f : m.fits)
    fits.push_back({{"model", f.model},
                    {"filter", text_or_null(f.filter)},
                    {"r2_a", optional(f.r2_a)},
                    {"r2_b", optional(f.r2_b)},
                    {"reason_a", text_or_null(f.reason_a)},
                    {"reason_b", text_or_null(f.reason_b)},
                    {"note", text_or_null(f.note)}});
  for (const auto& x : m.costs)
    costs.push_back({{"model", x.model},
                     {"filter", text_or_null(x.filter)},
                     {"cost", x.what},
                     {"a", x.a},
                     {"b", x.b},
                     {"ratio", optional(x.ratio)},
                     {"se_a", optional(x.se_a)},
                     {"se_b", optional(x.se_b)},
                     {"memory_share_a", optional(x.share_a)},
                     {"memory_share_b", optional(x.share_b)},
                     {"differs", x.differs}});
  return {{"compared", compared(m.why)},
          {"settings_differ", differences(m.settings)},
          {"fits", fits},
          {"costs", costs},
          {"only_a", m.only_a},
          {"only_b", m.only_b},
          {"judged", m.judged()},
          {"differing", m.differing()}};
}

}  // namespace

nlohmann::json to_json(const Comparison& c) {
  return {{"rows", rows_json(c.rows)},
          {"thesis", thesis_json(c.thesis)},
          {"cost_model", cost_model_json(c.cost_model)},
          {"only_a", c.only_a},
          {"only_b", c.only_b},
          {"context_differences", differences(c.context)},
          {"memory", memory_json(c.memory)},
          {"memory_differs", c.memory_differs()},
          {"speed_vs_error", study_json(c.study)},
          {"worse", c.worse()}};
}

}  // namespace raycurve
