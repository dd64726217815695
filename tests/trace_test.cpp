#include "raycurve/sim/trace.hpp"

#include <catch2/catch.hpp>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "raycurve/sim/error.hpp"
#include "sim_traces.hpp"

using namespace raycurve::sim;

TEST_CASE("Both din dialects parse, with comments, blank lines and 0x prefixes", "[trace]") {
  const auto t = parse_din(
      "# a comment\n"
      "r 1000 4\n"
      "\n"
      "w 0x2000 10   # trailing comment\n"
      "i 400 4\n"
      "0 1004\n"
      "1\t2008\n"
      "2 ffffffffffffffff\n"
      "r ffffffffffffffff 1\n",
      "t.din");
  REQUIRE(t.size() == 7);
  CHECK(t[0] == Access{0x1000, 4, AccessKind::read});
  CHECK(t[1] == Access{0x2000, 16, AccessKind::write});
  CHECK(t[2] == Access{0x400, 4, AccessKind::instruction});
  CHECK(t[3] == Access{0x1004, 1, AccessKind::read});
  CHECK(t[4] == Access{0x2008, 1, AccessKind::write});
  CHECK(t[5] == Access{~uint64_t{0}, 1, AccessKind::instruction});
  CHECK(t[6] == Access{~uint64_t{0}, 1, AccessKind::read});
}

TEST_CASE("Malformed din lines are refused with file and line", "[trace]") {
  const struct {
    const char* text;
    const char* why;
  } bad[] = {
      {"r 10 4\nx 10 4\n", "t.din:2: unknown access type 'x'"},
      {"r 10\n", "t.din:1: expected 3 fields"},
      {"0 10 4\n", "t.din:1: expected 2 fields"},
      {"r zz 4\n", "t.din:1: address 'zz' is not hexadecimal"},
      {"r 10000000000000000 4\n", "overflows 64 bits"},
      {"r 10 0\n", "t.din:1: size 0"},
      {"r 10 100000000\n", "exceeds 1000"},
      {"r 10 1001\n", "exceeds 1000"},
      {"r fffffffffffffffe 4\n", "runs past the top"},
      {"3 10\n", "escape"},
      {"\n\n4 10\n", "t.din:3: traditional din label 4 (cache flush)"},
      {"r -10 4\n", "not hexadecimal"},
  };
  for (const auto& b : bad) {
    INFO(b.text);
    CHECK_THROWS_AS(parse_din(b.text, "t.din"), TraceError);
    CHECK_THROWS_WITH(parse_din(b.text, "t.din"), Catch::Contains(b.why));
  }
  CHECK(parse_din("", "empty.din").empty());
}

TEST_CASE("The binary format round trips any trace and is compact on ray-like traces", "[trace]") {
  const auto rays = raycurve::sim::testing::ray_trace(20, 5);
  std::vector<Access> mixed = raycurve::sim::testing::random_trace(2000, ~uint64_t{0} - 1000, 6);
  mixed.push_back({~uint64_t{0}, 1, AccessKind::instruction});
  mixed.push_back({0, 0x1000, AccessKind::write});
  for (const std::vector<Access>* trace : {&rays, static_cast<const std::vector<Access>*>(&mixed)}) {
    std::ostringstream out;
    {
      BinWriter w(out);
      for (const Access& a : *trace) w.put(a.address, a.size, a.kind);
    }
    const std::string bytes = out.str();
    CHECK(parse_bin(bytes, "t.bin") == *trace);
    // Footprint neighbours are 4, 256 or 16384 bytes apart here: 2 or 3 bytes a record, not 16.
    if (trace == &rays) CHECK(double(bytes.size()) / double(rays.size()) < 3.0);
  }
}

TEST_CASE("Malformed binary traces are refused with the byte offset", "[trace]") {
  const std::string magic(kBinMagic);
  CHECK_THROWS_WITH(parse_bin("RCTRACE\x02", "t.bin"), Catch::Contains("not a raycurve binary trace"));
  CHECK_THROWS_WITH(parse_bin("", "t.bin"), Catch::Contains("not a raycurve binary trace"));
  CHECK_THROWS_WITH(parse_bin(magic + std::string(1, '\0'), "t.bin"),
                    Catch::Contains("byte 8: record truncated"));
  CHECK_THROWS_WITH(parse_bin(magic + std::string("\x00\x80", 2), "t.bin"), Catch::Contains("truncated"));
  CHECK_THROWS_WITH(parse_bin(magic + std::string("\x03\x00", 2), "t.bin"),
                    Catch::Contains("bad record tag"));
  CHECK_THROWS_WITH(parse_bin(magic + std::string("\x08\x00", 2), "t.bin"),
                    Catch::Contains("bad record tag"));
  CHECK_THROWS_WITH(parse_bin(magic + std::string("\x04\x00\x00", 3), "t.bin"), Catch::Contains("size 0"));
  CHECK_THROWS_WITH(
      parse_bin(magic + std::string("\x00\xff\xff\xff\xff\xff\xff\xff\xff\xff\x7f", 11), "t.bin"),
      Catch::Contains("overflows"));
  // Address -2 (zigzag 3) with size 4 runs past the top of the address space.
  CHECK_THROWS_WITH(parse_bin(magic + "\x04\x03\x04", "t.bin"), Catch::Contains("past the top"));
  CHECK(parse_bin(magic, "t.bin").empty());
  // Found by fuzzing: a record claiming a 4 GB access made the miss classifier allocate gigabytes.
  // Sizes stop at a page: 4096 is accepted, 4097 refused (LEB128 0x81 0x20).
  CHECK(parse_bin(magic + std::string("\x04\x00\x80\x20", 4), "t.bin").at(0).size == 4096);
  CHECK_THROWS_WITH(parse_bin(magic + std::string("\x04\x00\x81\x20", 4), "t.bin"),
                    Catch::Contains("not in 1..4096"));
}

TEST_CASE("din writer output reads back; files are read and formats detected", "[trace]") {
  const auto dir =
      std::filesystem::temp_directory_path() / ("raycurve-trace-test-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const auto rays = raycurve::sim::testing::ray_trace(5, 9);
  {
    std::ofstream f(dir / "t.din");
    DinWriter w(f);
    for (const Access& a : rays) w.access(a.address, a.size, a.kind == AccessKind::write);
    w.instruction(0x400, 4);
  }
  auto back = read_trace((dir / "t.din").string(), TraceFormat::din);
  REQUIRE(back.size() == rays.size() + 1);
  back.pop_back();
  CHECK(back == rays);
  {
    std::ofstream f(dir / "t.bin", std::ios::binary);
    BinWriter w(f);
    for (const Access& a : rays) w.access(a.address, a.size, false);
  }
  CHECK(read_trace((dir / "t.bin").string(), TraceFormat::din, true) == rays);
  CHECK(read_trace((dir / "t.din").string(), TraceFormat::bin, true).size() == rays.size() + 1);
  CHECK_THROWS_WITH(read_trace((dir / "missing.din").string(), TraceFormat::din),
                    Catch::Contains("missing.din: cannot open"));
  std::filesystem::remove_all(dir);
}
