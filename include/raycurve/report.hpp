// Reports: the versioned JSON that runs write, and the facts about the machine and build that every report
// carries. Files are written atomically: a failed or interrupted write never replaces a good file.
#pragma once

#include <initializer_list>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace raycurve {

inline constexpr const char* kReportSchema = "raycurve-report/1";

// The commit this build compiled, recorded when it was built (cmake/build_commit.cmake): 12 hex digits,
// then "-dirty-" and 8 hex digits hashing the differences when the compiled files (everything but
// documentation, reports/, tests/, scripts/ and .ci/) were not the commit's; "unknown" when the source
// was not a git checkout. Running the program later from a changed or other checkout does not alter it.
const char* build_commit();

// raycurve's version (the CMake project's).
const char* raycurve_version();

// date (UTC, ISO 8601), host, cpu, kernel, compiler, flags, build type, git commit (build_commit()),
// raycurve version.
nlohmann::json report_context();

// The value at a path of object keys in a report read from a file, or nullptr where some key is missing or
// some value on the way is not an object: what reads a report uses it instead of operator[], which is
// undefined for a missing key in a const object. json_number: the same, only for a number.
const nlohmann::json* json_at(const nlohmann::json& j, std::initializer_list<const char*> keys);
// The same for a path held in a list (a table of paths).
const nlohmann::json* json_at(const nlohmann::json& j, std::span<const char* const> keys);
const nlohmann::json* json_number(const nlohmann::json& j, std::initializer_list<const char*> keys);
// A path of keys as a field's name: {"context", "suite", "matrix"} -> "context.suite.matrix".
std::string field_name(std::span<const char* const> keys);
// A value of a report as text: a string as it is, anything else as JSON, "-" where it is missing
// (nullptr or null).
std::string value_text(const nlohmann::json* v);
// A whole number >= 0, stored signed (built in memory) or unsigned (parsed).
bool is_count(const nlohmann::json& v);

// A result's relative_error: for each policy of `simulated` ({policy: {L1: {misses, ...}, ...} or null}),
// its simulated L1 misses against the measured L1 fills, {policy: {L1_vs_l1d_fills: (simulated -
// measured) / measured}}; an empty object where the fills are not positive.
nlohmann::json l1_relative_errors(const nlohmann::json& simulated, double l1d_fills);

// reports/runs/<host>-<UTC time>.json under `dir`.
std::string default_report_path(const std::string& dir = "reports/runs");

// A file written whole or not at all: it streams into a temporary file beside `path`, which takes that
// name only in commit(), after a flush to disk. Destroyed uncommitted (a failure, an exception on the way)
// it removes the temporary, and the folders it created, and leaves any file at `path` as it was. Creates
// missing parent folders. The constructor and commit() throw InputError naming the path and the system's
// reason (the first failed write's, for a write that failed on the way).
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return *stream_; }
  void commit();

 private:
  class Buffer;
  [[noreturn]] void fail(int error);
  void discard();  // closes and removes the temporary and the folders created for it
  std::string path_, temporary_;
  std::vector<std::string> created_;  // folders created for the file, deepest first
  std::unique_ptr<Buffer> buffer_;
  std::unique_ptr<std::ostream> stream_;
  bool committed_ = false;
};

// `contents` through an AtomicFile.
void write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace raycurve
