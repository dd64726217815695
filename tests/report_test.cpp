#include "raycurve/report.hpp"

#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include <cctype>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "raycurve/error.hpp"

using namespace raycurve;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("raycurve-report-test-" + std::to_string(getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// True when `s` has the shape of `pattern`, where 'd' stands for any digit and other characters for
// themselves.
bool matches_shape(const std::string& s, const std::string& pattern) {
  if (s.size() != pattern.size()) return false;
  for (size_t i = 0; i < s.size(); ++i)
    if (pattern[i] == 'd' ? !std::isdigit(static_cast<unsigned char>(s[i])) : s[i] != pattern[i])
      return false;
  return true;
}

size_t files_in(const fs::path& dir) {
  return size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

// Runs `write` under a file size limit of `bytes`, with SIGXFSZ ignored so that a write past it reports
// EFBIG instead of killing the process; returns the InputError's message ("" when none was thrown).
template <class F>
std::string under_file_size_limit(rlim_t bytes, F&& write) {
  rlimit old{};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &old) == 0);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = bytes;
  REQUIRE(setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string message;
  try {
    write();
  } catch (const InputError& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  return message;
}

}  // namespace

TEST_CASE("json_at follows object keys and stops at anything else, is_count takes both signs' storage",
          "[report]") {
  const nlohmann::json j = nlohmann::json::parse(R"({"a":{"b":{"c":3,"s":"x"},"n":null,"l":[1]}})");
  REQUIRE(json_at(j, {"a", "b", "c"}));
  CHECK(*json_at(j, {"a", "b", "c"}) == 3);
  CHECK(json_at(j, {}) == &j);
  CHECK(json_at(j, {"a", "missing"}) == nullptr);
  CHECK(json_at(j, {"a", "n", "x"}) == nullptr);  // through null
  CHECK(json_at(j, {"a", "l", "0"}) == nullptr);  // lists are not indexed by name
  CHECK(json_at(j, {"a", "b", "c", "d"}) == nullptr);
  CHECK(json_number(j, {"a", "b", "c"}) != nullptr);
  CHECK(json_number(j, {"a", "b", "s"}) == nullptr);
  CHECK(json_number(j, {"a", "n"}) == nullptr);
  CHECK(is_count(nlohmann::json::parse("7")));  // parsed: unsigned
  CHECK(is_count(nlohmann::json(int64_t{7})));  // built: signed
  CHECK(is_count(nlohmann::json(0)));
  CHECK_FALSE(is_count(nlohmann::json(-1)));
  CHECK_FALSE(is_count(nlohmann::json(1.0)));
  CHECK_FALSE(is_count(nlohmann::json("7")));
}

TEST_CASE("The report context names the machine and the build", "[report]") {
  const auto c = report_context();
  for (const char* key : {"date", "host", "cpu", "kernel", "compiler", "flags", "build_type", "git_commit"}) {
    INFO(key);
    REQUIRE(c.contains(key));
    CHECK_FALSE(c.at(key).get<std::string>().empty());
  }
  CHECK(matches_shape(c.at("date").get<std::string>(), "dddd-dd-ddTdd:dd:ddZ"));
  CHECK(c.at("kernel").get<std::string>().rfind("Linux", 0) == 0);
}

TEST_CASE("Default report paths are named by host and UTC time under reports/runs", "[report]") {
  const std::string p = default_report_path();
  CHECK(p.rfind("reports/runs/", 0) == 0);
  REQUIRE(p.size() > 22);
  CHECK(matches_shape(p.substr(p.size() - 22), "-ddddddddTddddddZ.json"));
  CHECK(p.find(report_context().at("host").get<std::string>()) != std::string::npos);
}

TEST_CASE("Atomic writes create folders, replace files whole and leave no temporary", "[report]") {
  TempDir t;
  const fs::path target = t.path / "a" / "b" / "report.json";
  write_file_atomically(target.string(), "first");
  CHECK(slurp(target) == "first");
  write_file_atomically(target.string(), "second, longer");
  CHECK(slurp(target) == "second, longer");
  CHECK(files_in(target.parent_path()) == 1);
}

TEST_CASE("A failed write leaves the previous file intact", "[report]") {
  TempDir t;
  const fs::path target = t.path / "report.json";
  write_file_atomically(target.string(), "good report");
  // Make the write itself fail part-way: a 16-byte file size limit.
  const std::string message =
      under_file_size_limit(16, [&] { write_file_atomically(target.string(), std::string(4096, 'x')); });
  CHECK(!message.empty());
  CHECK(message.find(target.string()) != std::string::npos);
  CHECK(slurp(target) == "good report");
  CHECK(files_in(t.path) == 1);
}

TEST_CASE("Unwritable paths are refused with the path named", "[report]") {
  TempDir t;
  const fs::path file = t.path / "plain-file";
  write_file_atomically(file.string(), "x");
  // A folder where a file is expected, and a file where a folder is expected.
  CHECK_THROWS_WITH(write_file_atomically(t.path.string(), "y"), Catch::Contains("is a directory"));
  CHECK_THROWS_WITH(write_file_atomically((file / "report.json").string(), "y"),
                    Catch::Contains("plain-file"));
  CHECK(slurp(file) == "x");
}

TEST_CASE("An AtomicFile streams, takes its name at commit, and leaves the old file when not committed",
          "[report]") {
  TempDir t;
  const fs::path target = t.path / "trace.din";
  write_file_atomically(target.string(), "old trace");
  std::string expected;
  {
    AtomicFile f(target.string());
    for (int i = 0; i < 100000; ++i) {  // many small writes across the buffer's boundaries
      f.stream() << "r " << std::hex << i * 64 << " 4\n";
      expected += "r " + (std::ostringstream() << std::hex << i * 64).str() + " 4\n";
    }
    f.stream().write(std::string(200000, 'x').data(), 200000);  // and one larger than the buffer
    expected += std::string(200000, 'x');
    CHECK(slurp(target) == "old trace");  // nothing replaced before commit
    CHECK(files_in(t.path) == 2);         // the old file and the temporary beside it
    f.commit();
  }
  CHECK(slurp(target) == expected);
  CHECK(files_in(t.path) == 1);
  {
    AtomicFile f(target.string());
    f.stream() << "half a trace";
  }  // dropped, as when a render fails after the trace began
  CHECK(slurp(target) == expected);
  CHECK(files_in(t.path) == 1);
}

TEST_CASE("An AtomicFile whose writes fail part-way refuses to commit, with the reason", "[report]") {
  TempDir t;
  const fs::path target = t.path / "trace.bin";
  write_file_atomically(target.string(), "good");
  const std::string message = under_file_size_limit(100000, [&] {
    AtomicFile f(target.string());
    for (int i = 0; i < 100000; ++i) f.stream() << "0123456789";  // 1 MB: past the limit on the way
    f.commit();
  });
  CHECK(message.find(target.string()) != std::string::npos);
  CHECK(message.find(std::strerror(EFBIG)) != std::string::npos);
  CHECK(slurp(target) == "good");
  CHECK(files_in(t.path) == 1);
}

TEST_CASE("An AtomicFile not committed removes the folders it created, and only those", "[report]") {
  TempDir t;
  const fs::path kept = t.path / "kept";
  fs::create_directories(kept);
  {
    AtomicFile f((kept / "new" / "deeper" / "trace.din").string());
    f.stream() << "r 0 4\n";
    CHECK(fs::is_directory(kept / "new" / "deeper"));
  }
  CHECK(!fs::exists(kept / "new"));
  CHECK(fs::is_directory(kept));  // it was there before
  // A write failing part-way in new folders leaves none of them either.
  const std::string message = under_file_size_limit(16, [&] {
    write_file_atomically((kept / "a" / "b" / "report.json").string(), std::string(4096, 'x'));
  });
  CHECK(!message.empty());
  CHECK(!fs::exists(kept / "a"));
  // Committed, the folders stay.
  write_file_atomically((kept / "c" / "d" / "report.json").string(), "ok");
  CHECK(slurp(kept / "c" / "d" / "report.json") == "ok");
  // A folder that something else filled meanwhile is left as it is.
  {
    AtomicFile f((kept / "e" / "trace.bin").string());
    std::ofstream(kept / "e" / "other") << "someone else's";
  }
  CHECK(slurp(kept / "e" / "other") == "someone else's");
  CHECK(files_in(kept / "e") == 1);
}

TEST_CASE("Relative errors hold each policy's simulated L1 misses against the measured L1 fills",
          "[report]") {
  const nlohmann::json simulated = {{"lru", {{"L1", {{"misses", 150}}}, {"L2", {{"misses", 40}}}}},
                                    {"plru", {{"L1", {{"misses", 50}}}}},
                                    {"random", nullptr},                   // nothing simulated
                                    {"fifo", {{"L2", {{"misses", 9}}}}}};  // no L1
  const nlohmann::json e = l1_relative_errors(simulated, 100);
  CHECK(e.size() == 2);
  CHECK(e["lru"]["L1_vs_l1d_fills"].get<double>() == Approx(0.5));
  CHECK(e["plru"]["L1_vs_l1d_fills"].get<double>() == Approx(-0.5));
  CHECK(l1_relative_errors(simulated, 0).empty());  // no fills to hold them against
  CHECK(l1_relative_errors(nlohmann::json(), 100).empty());
}
