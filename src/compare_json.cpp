#include "raycurve/compare_json.hpp"

#include <optional>

namespace raycurve {

nlohmann::json to_json(const Comparison& c) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ComparisonRow& r : c.rows) {
    nlohmann::json m = nlohmann::json::object();
    for (const auto& [name, ma, mb] : r.misses) m[name] = {{"a", ma}, {"b", mb}};
    nlohmann::json measured = nlohmann::json::object();
    for (const ComparisonRow::Measured& x : r.measured)
      measured[x.key] = {{"a", x.a}, {"b", x.b}, {"ratio", x.ratio}, {"noise", x.noise}, {"moved", x.moved}};
    rows.push_back({{"experiment", r.key},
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
  nlohmann::json memory = nlohmann::json::array();
  const auto range = [](const LatencyRange& r) -> nlohmann::json {
    if (!r.present) return nullptr;
    return {{"a_ns_min", r.a_min}, {"a_ns_max", r.a_max}, {"b_ns_min", r.b_min},
            {"b_ns_max", r.b_max}, {"ratio", r.ratio},    {"differs", r.differs}};
  };
  const auto paused = [](const PauseVerdict& p) -> nlohmann::json {
    if (!p.present) return nullptr;
    return {{"lost_in_time", p.lost_in_time}, {"ratio", p.ratio}};
  };
  for (const MemoryReading& m : c.memory)
    memory.push_back({{"bytes", m.bytes},
                      {"dependent", range(m.dependent)},
                      {"floor", range(m.floor)},
                      {"paused", {{"a", paused(m.paused_a)}, {"b", paused(m.paused_b)}}},
                      {"differs", m.differs()}});
  const auto differences = [](const std::vector<ContextDifference>& list) {
    nlohmann::json out = nlohmann::json::array();
    for (const ContextDifference& d : list) out.push_back({{"field", d.field}, {"a", d.a}, {"b", d.b}});
    return out;
  };
  const nlohmann::json context = differences(c.context);
  nlohmann::json study_rows = nlohmann::json::array();
  for (const StudyRow& r : c.study.rows)
    study_rows.push_back({{"part", r.part},
                          {"row", r.key},
                          {"reading", r.reading},
                          {"a", r.a},
                          {"b", r.b},
                          {"ratio", r.ratio},
                          {"noise", r.noise ? nlohmann::json(*r.noise) : nlohmann::json()},
                          {"moved", r.moved},
                          {"error_a", r.error_a},
                          {"error_b", r.error_b},
                          {"error_differs", r.error_differs},
                          {"same_work", r.same_work},
                          {"same_levels", r.same_levels}});
  const auto compared = [](const std::string& why) -> nlohmann::json {
    return why.empty() ? nlohmann::json("compared") : nlohmann::json("not compared: " + why);
  };
  const nlohmann::json study = {{"simulator", compared(c.study.simulator)},
                                {"renderer", compared(c.study.renderer)},
                                {"rows", study_rows},
                                {"only_a", c.study.only_a},
                                {"only_b", c.study.only_b}};
  nlohmann::json thesis = nullptr;
  if (c.thesis.why != "neither report has one") {
    const ThesisComparison& t = c.thesis;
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
    for (const auto& x : t.claims)
      claims.push_back({{"id", x.id}, {"claim", x.claim}, {"a", x.a}, {"b", x.b}});
    thesis = {{"compared", compared(t.why)},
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
  nlohmann::json cost = nullptr;
  if (c.cost_model.why != "neither report has one") {
    const CostModelComparison& m = c.cost_model;
    const auto optional = [](const std::optional<double>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json();
    };
    const auto reason = [](const std::string& r) { return r.empty() ? nlohmann::json() : nlohmann::json(r); };
    nlohmann::json fits = nlohmann::json::array(), costs = nlohmann::json::array();
    for (const auto& f : m.fits)
      fits.push_back({{"model", f.model},
                      {"filter", f.filter.empty() ? nlohmann::json() : nlohmann::json(f.filter)},
                      {"r2_a", optional(f.r2_a)},
                      {"r2_b", optional(f.r2_b)},
                      {"reason_a", reason(f.reason_a)},
                      {"reason_b", reason(f.reason_b)},
                      {"note", reason(f.note)}});
    for (const auto& x : m.costs)
      costs.push_back({{"model", x.model},
                       {"filter", x.filter.empty() ? nlohmann::json() : nlohmann::json(x.filter)},
                       {"cost", x.what},
                       {"a", x.a},
                       {"b", x.b},
                       {"ratio", optional(x.ratio)},
                       {"se_a", optional(x.se_a)},
                       {"se_b", optional(x.se_b)},
                       {"memory_share_a", optional(x.share_a)},
                       {"memory_share_b", optional(x.share_b)},
                       {"differs", x.differs}});
    cost = {{"compared", compared(m.why)},
            {"settings_differ", differences(m.settings)},
            {"fits", fits},
            {"costs", costs},
            {"only_a", m.only_a},
            {"only_b", m.only_b},
            {"judged", m.judged()},
            {"differing", m.differing()}};
  }
  return {{"rows", rows},
          {"thesis", thesis},
          {"cost_model", cost},
          {"only_a", c.only_a},
          {"only_b", c.only_b},
          {"context_differences", context},
          {"memory", memory},
          {"memory_differs", c.memory_differs()},
          {"speed_vs_error", study},
          {"worse", c.worse()}};
}

}  // namespace raycurve
