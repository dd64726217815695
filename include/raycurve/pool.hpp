// Repeated runs of the same experiments (separate processes, at other times) joined into one report
// whose spreads are those between the runs: each experiment's times all kept (the median, min and max
// over every repetition of every run, `time.runs` each run's median), each counter's value the median of
// the runs' values with the min and max over all their repetitions (`runs` each run's value), relative
// errors and the cost model recomputed. compare then judges a change against how far the runs
// themselves lay apart, not only the repetitions within one process (docs/methodology.md). Reports from
// different machines, builds or simulated hierarchies, of different experiments, thesis sweeps and
// partial runs are refused.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

// Repeated runs pooled (above); `names` label the reports in errors and in context.pooled. At least two.
// Throws InputError.
nlohmann::json pool_reports(const std::vector<nlohmann::json>& runs, const std::vector<std::string>& names);

}  // namespace raycurve
