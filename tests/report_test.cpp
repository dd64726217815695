#include "raycurve/report.hpp"

#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "raycurve/error.hpp"
#include "support.hpp"

using namespace raycurve;
using namespace raycurve::test;
namespace fs = std::filesystem;

namespace {

// True when `s` has the shape of `pattern`, where 'd' stands for any digit and other characters for
// themselves.
bool matches_shape(const std::string& s, const std::string& pattern) {
  if (s.size() != pattern.size()) return false;
  for (size_t i = 0; i < s.size(); ++i)
    if (pattern[i] == 'd' ? !std::isdigit(static_cast<unsigned char>(s[i])) : s[i] != pattern[i])
      return false;
  return true;
}

// A commit name as build_commit() gives it: 12 hex digits, optionally "-dirty-" and 8 more.
bool is_commit_name(const std::string& s) {
  auto hex = [&](size_t from, size_t n) {
    if (s.size() < from + n) return false;
    for (size_t i = from; i < from + n; ++i)
      if (!std::isxdigit(static_cast<unsigned char>(s[i])) || std::isupper(static_cast<unsigned char>(s[i])))
        return false;
    return true;
  };
  if (s.size() == 12) return hex(0, 12);
  return s.size() == 27 && hex(0, 12) && s.compare(12, 7, "-dirty-") == 0 && hex(19, 8);
}

// Runs a program and returns its standard output with trailing newlines dropped; fails the test when it
// exits non-zero.
std::string output_of(const Args& argv) {
  const Result r = run_program(argv);
  INFO(argv << ": " << r.err);
  REQUIRE(r.status == 0);
  std::string out = r.out;
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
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

TEST_CASE("The report names the commit recorded at build time", "[report]") {
  const std::string commit = build_commit();
  CHECK(report_context().at("git_commit").get<std::string>() == commit);
  INFO(commit);
  // This test is built from a git checkout, so the commit is known.
  CHECK(is_commit_name(commit));
}

TEST_CASE("cmake/build_commit.cmake names the commit and hashes the compiled files' changes", "[report]") {
  ScratchDir tmp("tmp-dir");
  const fs::path repo = tmp.path() / "repo";
  const fs::path out = tmp.path() / "build_commit.cpp";
  const Args git = {"git", "-C", repo.string()};
  const Args commit =
      git + Args{"-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false", "commit", "-q"};
  auto record = [&](const fs::path& source) {
    output_of({RAYCURVE_CMAKE_COMMAND, "-DSOURCE_DIR=" + source.string(), "-DOUTPUT=" + out.string(), "-P",
               std::string(RAYCURVE_TEST_DIR) + "/../cmake/build_commit.cmake"});
    const std::string text = slurp(out);
    const auto open = text.find("return \"");
    REQUIRE(open != std::string::npos);
    const auto close = text.find('"', open + 8);
    REQUIRE(close != std::string::npos);
    return text.substr(open + 8, close - open - 8);
  };

  write_file(repo / "src" / "a.cpp", "int a() { return 1; }\n");
  write_file(repo / "README.md", "# readme\n");
  write_file(repo / "tests" / "t.cpp", "// test\n");
  write_file(repo / ".gitignore", "build/\n");
  write_file(repo / ".gitattributes", "cmake/archive_commit.txt export-subst\n");
  write_file(repo / "cmake" / "archive_commit.txt", "$Format:%H$\n");
  output_of(git + Args{"init", "-q"});
  output_of(git + Args{"add", "-A"});
  output_of(commit + Args{"-m", "first"});
  const std::string head = output_of(git + Args{"rev-parse", "--short=12", "HEAD"});
  REQUIRE(head.size() == 12);

  CHECK(record(repo) == head);
  // Unchanged: the file is not rewritten, so nothing recompiles.
  const auto written = fs::last_write_time(out);
  fs::last_write_time(out, written - std::chrono::hours(1));
  CHECK(record(repo) == head);
  CHECK(fs::last_write_time(out) == written - std::chrono::hours(1));

  // Documentation, tests and reports are not compiled: editing them leaves the build clean, and so do
  // ignored files.
  write_file(repo / "README.md", "# readme, edited\n");
  write_file(repo / "tests" / "t.cpp", "// test, edited\n");
  write_file(repo / "reports" / "run.json", "{}\n");
  write_file(repo / "build" / "x.o", "object\n");
  CHECK(record(repo) == head);

  // An edit to compiled source makes it dirty, with a hash of the edit.
  write_file(repo / "src" / "a.cpp", "int a() { return 2; }\n");
  const std::string edit2 = record(repo);
  CHECK(is_commit_name(edit2));
  CHECK(edit2.rfind(head + "-dirty-", 0) == 0);
  write_file(repo / "src" / "a.cpp", "int a() { return 3; }\n");
  const std::string edit3 = record(repo);
  CHECK(edit3.rfind(head + "-dirty-", 0) == 0);
  CHECK(edit3 != edit2);
  // The same edit gives the same name, staged or not.
  write_file(repo / "src" / "a.cpp", "int a() { return 2; }\n");
  CHECK(record(repo) == edit2);
  output_of(git + Args{"add", "src/a.cpp"});
  CHECK(record(repo) == edit2);

  // Back to the commit's content: clean again. An untracked compiled file is a change too, and its
  // content counts.
  output_of(git + Args{"checkout", "-q", "HEAD", "--", "src/a.cpp"});
  CHECK(record(repo) == head);
  write_file(repo / "src" / "b.cpp", "int b() { return 1; }\n");
  const std::string untracked1 = record(repo);
  CHECK(untracked1.rfind(head + "-dirty-", 0) == 0);
  write_file(repo / "src" / "b.cpp", "int b() { return 2; }\n");
  const std::string untracked2 = record(repo);
  CHECK(untracked2.rfind(head + "-dirty-", 0) == 0);
  CHECK(untracked2 != untracked1);

  // A new commit is named as such, and a tree that is not a git checkout is "unknown".
  output_of(git + Args{"add", "-A"});
  output_of(commit + Args{"-m", "second"});
  const std::string head2 = output_of(git + Args{"rev-parse", "--short=12", "HEAD"});
  CHECK(head2 != head);
  CHECK(record(repo) == head2);
  fs::create_directories(tmp.path() / "plain");
  CHECK(record(tmp.path() / "plain") == "unknown");
  // A copy of the tree that is not a checkout, with the archive file as the repository holds it: unknown.
  fs::copy(repo, tmp.path() / "copy", fs::copy_options::recursive);
  fs::remove_all(tmp.path() / "copy" / ".git");
  CHECK(record(tmp.path() / "copy") == "unknown");
  // Unpacked from git archive, which writes the commit into cmake/archive_commit.txt: that commit, marked
  // as an archive, also where the archive lies inside another checkout (not that checkout's commit).
  for (const fs::path& where : {tmp.path() / "unpacked", repo / "build" / "unpacked"}) {
    fs::create_directories(where);
    const fs::path tar = tmp.path() / "head.tar";
    output_of(git + Args{"archive", "--output=" + tar.string(), "HEAD"});
    output_of({"tar", "-x", "-f", tar.string(), "-C", where.string()});
    REQUIRE(fs::exists(where / "src" / "a.cpp"));
    INFO(where);
    CHECK(record(where) == head2 + "-archive");
  }
}

TEST_CASE("Default report paths are named by host and UTC time under reports/runs", "[report]") {
  const std::string p = default_report_path();
  CHECK(p.rfind("reports/runs/", 0) == 0);
  REQUIRE(p.size() > 22);
  CHECK(matches_shape(p.substr(p.size() - 22), "-ddddddddTddddddZ.json"));
  CHECK(p.find(report_context().at("host").get<std::string>()) != std::string::npos);
}

TEST_CASE("Atomic writes create folders, replace files whole and leave no temporary", "[report]") {
  ScratchDir t("t-dir");
  const fs::path target = t.path() / "a" / "b" / "report.json";
  write_file_atomically(target.string(), "first");
  CHECK(slurp(target) == "first");
  write_file_atomically(target.string(), "second, longer");
  CHECK(slurp(target) == "second, longer");
  CHECK(files_in(target.parent_path()) == 1);
}

TEST_CASE("A failed write leaves the previous file intact", "[report]") {
  ScratchDir t("t-dir");
  const fs::path target = t.path() / "report.json";
  write_file_atomically(target.string(), "good report");
  // Make the write itself fail part-way: a 16-byte file size limit.
  const std::string message =
      under_file_size_limit(16, [&] { write_file_atomically(target.string(), std::string(4096, 'x')); });
  CHECK(!message.empty());
  CHECK(message.find(target.string()) != std::string::npos);
  CHECK(slurp(target) == "good report");
  CHECK(files_in(t.path()) == 1);
}

TEST_CASE("Unwritable paths are refused with the path named", "[report]") {
  ScratchDir t("t-dir");
  const fs::path file = t.path() / "plain-file";
  write_file_atomically(file.string(), "x");
  // A folder where a file is expected, and a file where a folder is expected.
  CHECK_THROWS_WITH(write_file_atomically(t.path().string(), "y"), Catch::Contains("is a directory"));
  CHECK_THROWS_WITH(write_file_atomically((file / "report.json").string(), "y"),
                    Catch::Contains("plain-file"));
  CHECK(slurp(file) == "x");
}

TEST_CASE("An AtomicFile streams, takes its name at commit, and leaves the old file when not committed",
          "[report]") {
  ScratchDir t("t-dir");
  const fs::path target = t.path() / "trace.din";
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
    CHECK(files_in(t.path()) == 2);       // the old file and the temporary beside it
    f.commit();
  }
  CHECK(slurp(target) == expected);
  CHECK(files_in(t.path()) == 1);
  {
    AtomicFile f(target.string());
    f.stream() << "half a trace";
  }  // dropped, as when a render fails after the trace began
  CHECK(slurp(target) == expected);
  CHECK(files_in(t.path()) == 1);
}

TEST_CASE("An AtomicFile whose writes fail part-way refuses to commit, with the reason", "[report]") {
  ScratchDir t("t-dir");
  const fs::path target = t.path() / "trace.bin";
  write_file_atomically(target.string(), "good");
  const std::string message = under_file_size_limit(100000, [&] {
    AtomicFile f(target.string());
    for (int i = 0; i < 100000; ++i) f.stream() << "0123456789";  // 1 MB: past the limit on the way
    f.commit();
  });
  CHECK(message.find(target.string()) != std::string::npos);
  CHECK(message.find(std::strerror(EFBIG)) != std::string::npos);
  CHECK(slurp(target) == "good");
  CHECK(files_in(t.path()) == 1);
}

TEST_CASE("An AtomicFile not committed removes the folders it created, and only those", "[report]") {
  ScratchDir t("t-dir");
  const fs::path kept = t.path() / "kept";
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
    write_file(kept / "e" / "other", "someone else's");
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
