// A report in the formats other tools read. One entry per result (a run's experiments; a thesis sweep's
// rows where the report has no results).
//
// gbench: Google Benchmark's JSON ({"context", "benchmarks"}), which its tools/compare.py and benchmark
//   dashboards read: each experiment one "iteration" entry named
//   "render/<scene>/<layout>/<voxel>/<filter>/<gradient>/<rays>/image:<W>x<H>/step:<s>/cameras:<list|all>"
//   (the same name for the same experiment in any report), real_time its median time and cpu_time its
//   median task-clock in ns (the real time where no task-clock was counted), repetitions its count, and
//   as user counters the samples, filter applications, time per sample, each simulated level's misses
//   per policy, the voxel loads' own L1 misses and every measured event. A thesis sweep has no times:
//   it is refused (InputError) in this format.
// csv: RFC 4180, a header and one row per result, every field of the experiment's definition, its
//   times, counts, simulated accesses and misses per level and policy, and each measured event; an empty
//   field where a result lacks one.
// markdown: a GitHub-flavoured table for papers: the definition, ns per sample and the misses per filter
//   application (simulated under lru, and measured where counted).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace raycurve {

enum class ExportFormat { gbench, csv, markdown };

// "gbench", "csv" or "markdown".
bool parse_export_format(const std::string& name, ExportFormat& out);
inline constexpr const char* kExportFormats = "gbench, csv or markdown";

// The stable benchmark name of an experiment (see above).
std::string benchmark_name(const nlohmann::json& result);

// `report` (as read_report returns it) in `format`. `source` names the report in the errors (InputError:
// a thesis sweep as gbench).
std::string export_report(const nlohmann::json& report, ExportFormat format, const std::string& source);

}  // namespace raycurve
