// Fuzzes reading, comparing, exporting, merging and pooling reports: the input is a report file. A
// report that read_report refuses raises InputError; one it accepts must export in every format, compare
// with itself, with an empty report (both ways) and with a twin that differs in one value (both ways: one
// leaf, picked by a hash of the input, made another type or another number, so that each field compare
// reads meets a value of the other kind on the other side), merge as one shard (its cost model or thesis
// claims recomputed) and pool with a copy of itself dated later as two runs, raising nothing but
// InputError. Every other exception (a JSON type error from a field read unchecked) is a finding.
#include <cstdint>
#include <iterator>
#include <string>

#include "fuzz_input.hpp"
#include "raycurve/compare.hpp"
#include "raycurve/compare_json.hpp"
#include "raycurve/error.hpp"
#include "raycurve/export.hpp"
#include "raycurve/merge.hpp"
#include "raycurve/pool.hpp"
#include "raycurve/report_read.hpp"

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
  for (ExportFormat f : {ExportFormat::gbench, ExportFormat::csv, ExportFormat::markdown}) {
    try {
      (void)export_report(report, f, path);
    } catch (const InputError&) {
    }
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
  // The twin: one leaf of the report replaced, chosen with the replacement by a hash of the input.
  const nlohmann::json leaves = report.flatten();
  if (!leaves.empty()) {
    uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (size_t i = 0; i < size; ++i) h = (h ^ data[i]) * 1099511628211ull;
    auto leaf = leaves.begin();
    std::advance(leaf, long(h % leaves.size()));
    const nlohmann::json& was = leaf.value();
    const nlohmann::json other[] = {
        "x",
        was.is_number() ? nlohmann::json(2 * was.get<double>() + 1) : nlohmann::json(7),
        -1,
        nullptr,
        nlohmann::json::object(),
        nlohmann::json::array(),
        true,
        0.0};
    nlohmann::json twin = report;
    twin[nlohmann::json::json_pointer(leaf.key())] = other[(h >> 32) % std::size(other)];
    const std::string text = twin.dump();
    const std::string twin_path =
        fuzz::as_file(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "-twin.json");
    try {
      const nlohmann::json checked = read_report(twin_path);
      for (const auto& [a, b] : {std::pair{&full, &checked}, std::pair{&checked, &full}}) {
        try {
          (void)to_json(compare_reports(*a, *b)).dump();
        } catch (const InputError&) {
        }
      }
    } catch (const InputError&) {
    }
  }
  try {
    (void)merge_reports({report}, {path}).dump();
  } catch (const InputError&) {
  }
  // Pooled with itself, which pool refuses as one run given twice, and with a copy dated later, which
  // it pools (read_report has made sure of the context).
  try {
    (void)pool_reports({report, report}, {path, path}).dump();
  } catch (const InputError&) {
  }
  nlohmann::json later = report;
  later["context"]["date"] = "a later run";
  try {
    (void)pool_reports({report, later}, {path, path}).dump();
  } catch (const InputError&) {
  }
  return 0;
}
