// The reports of the shards of one run (`raycurve run --shard I/N`) joined into one: results (and
// thesis rows) concatenated in experiment order, claims and the cost model recomputed, partial when any
// shard was or one is missing. Shards from different schemas, sweeps or shard counts, or that differ in
// what makes them one run (MergeOptions), are refused.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

struct MergeOptions {
  // Join shards that differ in what makes them one run (the commit, the run's matrix of experiments,
  // the repetitions, the simulated hierarchy, the CPU of timed results; a thesis sweep's
  // configurations): context.merged.forced then lists each difference, and context.merged.flags says so.
  bool force = false;
};

// `names` label the reports in errors (file names). Throws InputError, also for shards that differ in
// what makes them one run, naming the field and the two shards (unless options.force).
nlohmann::json merge_reports(const std::vector<nlohmann::json>& shards, const std::vector<std::string>& names,
                             const MergeOptions& options = {});

}  // namespace raycurve
