// Reports: the versioned JSON that runs write, and the facts about the machine and build that every report
// carries. Files are written atomically: a failed or interrupted write never replaces a good file.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace raycurve {

inline constexpr const char* kReportSchema = "raycurve-report/1";

// date (UTC, ISO 8601), host, cpu, kernel, compiler, flags, build type, git commit, raycurve version.
nlohmann::json report_context();

// reports/runs/<host>-<UTC time>.json under `dir`.
std::string default_report_path(const std::string& dir = "reports/runs");

// Writes `contents` to a temporary file beside `path`, flushes it to disk and renames it over `path`.
// Creates missing parent folders. Throws InputError naming the path and the system's reason on failure,
// leaving any existing file at `path` untouched.
void write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace raycurve
