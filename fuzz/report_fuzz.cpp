// Fuzzes reading, comparing, merging and pooling reports: the input is a report file. A report that
// read_report refuses raises InputError; one it accepts must compare with itself and with an empty report
// (both ways), merge as one shard (its cost model or thesis claims recomputed) and pool with itself as two
// runs, raising nothing but InputError. Every other exception (a JSON type error from a field read unchecked)
// is a finding.
#include <cstdint>
#include <string>

#include "fuzz_input.hpp"
#include "raycurve/compare.hpp"
#include "raycurve/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace raycurve;
  const std::string path = fuzz::as_file(data, size, ".json");
  nlohmann::json report;
  try {
    report = read_report(path);
  } catch (const InputError&) {
    return 0;
  }
  try {
    (void)to_json(compare_reports(report, report)).dump();
  } catch (const InputError&) {
  }
  // Against a report with nothing in it, both ways: every part one side has and the other lacks.
  const nlohmann::json empty = {{"schema", report["schema"]},
                                {"context", nlohmann::json::object()},
                                {"results", nlohmann::json::array()}};
  const nlohmann::json& full = report;
  for (const auto& [a, b] : {std::pair{&full, &empty}, std::pair{&empty, &full}}) {
    try {
      (void)to_json(compare_reports(*a, *b)).dump();
    } catch (const InputError&) {
    }
  }
  try {
    (void)merge_reports({report}, {path}).dump();
  } catch (const InputError&) {
  }
  try {
    (void)pool_reports({report, report}, {path, path}).dump();
  } catch (const InputError&) {
  }
  return 0;
}
