// The command line as users run it: the real binary, its stdout, stderr and exit status.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {

struct Result {
  int status;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path scratch() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("raycurve-cli-test-" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

Result run(const std::string& args) {
  const fs::path out = scratch() / "stdout", err = scratch() / "stderr";
  const std::string cmd =
      std::string(RAYCURVE_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string() + " </dev/null";
  const int raw = std::system(cmd.c_str());
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : 128, slurp(out), slurp(err)};
}

size_t lines(const std::string& s) {
  return size_t(std::count(s.begin(), s.end(), '\n'));
}

}  // namespace

TEST_CASE("curve encodes and decodes the thesis's worked example", "[cli]") {
  auto r = run("curve --curve hilbert --order 2 --encode 3,1,2");
  CHECK(r.status == 0);
  CHECK(r.out == "20\n");
  r = run("curve --curve hilbert --order 2 --decode 20");
  CHECK(r.out == "3,1,2\n");
  CHECK(run("curve --curve morton --order 21 --encode 2097151,2097151,2097151").out ==
        "9223372036854775807\n");
  CHECK(run("curve --curve scanline --order 3 --encode 1,2,3").out ==
        std::to_string(1 + 2 * 8 + 3 * 64) + "\n");
  CHECK(run("curve --curve bricked --brick 2 --order 2 --decode 4").out == "0,0,1\n");
}

TEST_CASE("curve --dims prints every voxel once, in increasing offset", "[cli]") {
  for (const char* curve : {"scanline", "morton", "hilbert", "bricked"}) {
    const auto r = run(std::string("curve --curve ") + curve + " --dims 5,3,6 --brick 2");
    INFO(curve);
    REQUIRE(r.status == 0);
    std::istringstream in(r.out);
    std::string line;
    std::getline(in, line);
    CHECK(line == "offset,x,y,z");
    std::set<std::string> voxels;
    long expected = 0;
    while (std::getline(in, line)) {
      const auto comma = line.find(',');
      CHECK(std::stol(line.substr(0, comma)) == expected++);
      voxels.insert(line.substr(comma + 1));
    }
    CHECK(expected == 5 * 3 * 6);
    CHECK(voxels.size() == 5 * 3 * 6);
  }
}

TEST_CASE("Bad usage exits 2 with one line naming the option", "[cli]") {
  const struct {
    const char* args;
    const char* mentions;
  } cases[] = {
      {"curve --curve hilbert --dims 0,4,4", "--dims"},
      {"curve --curve hilbert --dims 4,4", "--dims"},
      {"curve --curve hilbert --dims 4,4,x", "--dims"},
      {"curve --curve hilbert --dims 4,4,2097153", "--dims"},
      {"curve --curve hilbert --dims -4,4,4", "--dims"},
      {"curve --curve peano --dims 4,4,4", "--curve"},
      {"curve --curve hilbert --order 22 --encode 1,1,1", "--order"},
      {"curve --curve hilbert --order 2 --encode 4,0,0", "--encode"},
      {"curve --curve hilbert --order 2 --decode 64", "--decode"},
      {"curve --curve hilbert --order 2", "--encode"},
      {"curve --curve bricked --dims 4,4,4 --brick 3", "--brick"},
      {"curve --dims 4,4,4", "--curve"},
      {"coherence --radii 70", "--radii"},
      {"coherence --dims 8,8,8 --radii 4", "--radii"},
      {"coherence --samples nan", "--samples"},
      {"coherence --layout zorder", "--layout"},
      {"run --samples 0", "--samples"},
      {"nosuchcommand", "nosuchcommand"},
      {"", "subcommand"},
  };
  for (const auto& c : cases) {
    const auto r = run(c.args);
    INFO(c.args << " -> " << r.err);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
  }
}

TEST_CASE("--help explains each subcommand and exits 0", "[cli]") {
  for (const char* args : {"--help", "run --help", "curve --help", "coherence --help"}) {
    const auto r = run(args);
    INFO(args);
    CHECK(r.status == 0);
    CHECK(r.out.find("Usage") != std::string::npos);
  }
  CHECK(run("--help").out.find("coherence") != std::string::npos);
}

TEST_CASE("coherence writes its JSON report and prints tables", "[cli]") {
  const fs::path report = scratch() / "coherence.json";
  const auto r = run("coherence --dims 32,32,20 --radii 1,2 --samples 50 --out " + report.string());
  REQUIRE(r.status == 0);
  CHECK(r.out.find("hilbert") != std::string::npos);
  const auto j = nlohmann::json::parse(slurp(report));
  CHECK(j.at("schema") == "raycurve-report/1");
  CHECK(j.at("results").size() == 4 * 2);
  const auto printed =
      nlohmann::json::parse(run("coherence --dims 32,32,20 --radii 1,2 --samples 50 --json").out);
  CHECK(printed.at("results") == j.at("results"));
}

TEST_CASE("run writes a report with results and prints its path", "[cli]") {
  const fs::path report = scratch() / "run" / "report.json";
  const auto r = run("run --quick --out " + report.string());
  REQUIRE(r.status == 0);
  CHECK(r.out.find("report: " + report.string()) != std::string::npos);
  const auto j = nlohmann::json::parse(slurp(report));
  CHECK(j.at("schema") == "raycurve-report/1");
  CHECK(j.at("context").contains("git_commit"));
  CHECK(j.at("results").is_array());
  CHECK_FALSE(j.at("results").empty());
}

TEST_CASE("run that cannot write its report exits 1 and keeps the old one", "[cli]") {
  const fs::path dir = scratch() / "blocked";
  fs::create_directories(dir);
  const fs::path file = dir / "plain-file";
  std::ofstream(file) << "keep";
  const auto r = run("run --quick --out " + (file / "report.json").string());
  CHECK(r.status == 1);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("plain-file") != std::string::npos);
  CHECK(slurp(file) == "keep");
}
