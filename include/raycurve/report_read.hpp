// Reading reports back: a file checked as a raycurve report, and the readings that compare, merge, pool,
// summary and export all take from one (an experiment's identity, a reading's spread, the pointer
// chases of its context).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

// Reads and checks a report: JSON, schema "raycurve-report/1", results a list, and every field that
// comparing and merging read of the type they read (times, counts, the experiment's definition, shard,
// thesis rows a list). Throws InputError naming the file and the field.
nlohmann::json read_report(const std::string& path);
// read_report in two steps, for a caller that looks at a file before knowing its kind: the file as
// JSON (InputError where it cannot be opened or is not JSON), then the checks of a report on it.
nlohmann::json read_json_report(const std::string& path);
nlohmann::json check_report(nlohmann::json report, const std::string& path);

// Report i's name in messages of merge and pool: names[i] (its file's), or "report i" where none is given.
std::string report_name(const std::vector<std::string>& names, size_t i);

// What matches an experiment across reports: "engine hilbert f32 tricubic central bent 24x24 step 1 cams
// 0,6".
std::string experiment_key(const nlohmann::json& result);

// (max - min) / middle of a reading: a time (median_s, min_s, max_s) or a counter value (value, min,
// max); 0 where the middle is not positive, the bounds the middle where absent. compare's noise.
double spread(const nlohmann::json& reading, const char* middle = "median_s", const char* min = "min_s",
              const char* max = "max_s");

// (max - min) / median of a pooled reading's `runs` (one number per run); none where it is not a list,
// holds no numbers, or their median is not positive.
std::optional<double> spread_of_runs(const nlohmann::json* runs);

// A report's pause test at a chase size (latency.hpp): whether one chain's loads slowed with a pause.
struct PauseVerdict {
  bool present = false;  // the report took one at this size
  bool lost_in_time = false;
  double ratio = 0;  // the longest pause's time per load over no pause's; 0 not judged
};

// The pointer chases of a report's context.miss_costs: each size's latencies (a pooled chase's, every
// run's), and the size of the chase past the last level taken for each volume size. Malformed entries
// are refused naming the field (`at` names the report: "a.json: "); a report without miss costs has none.
struct Chases {
  std::map<uint64_t, std::vector<double>> ns;     // chase bytes -> ns per load of each chase of that size
  std::map<uint64_t, std::vector<double>> floor;  // the same for the overlapped floors, where taken
  std::map<uint64_t, uint64_t> past_for_volume;   // volume bytes -> bytes of its chase past the last level
  std::map<uint64_t, PauseVerdict> paused;        // chase bytes -> its pause test, where taken
};
Chases read_chases(const nlohmann::json& context, const std::string& at);

}  // namespace raycurve
