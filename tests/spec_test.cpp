#include "raycurve/sim/spec.hpp"

#include <catch2/catch.hpp>

#include "raycurve/sim/error.hpp"

using namespace raycurve::sim;

TEST_CASE("Cache specs parse into sizes, ways, lines, sets and policies", "[spec]") {
  const LevelSpec l1 = parse_level_spec("L1=48K:12:64");
  CHECK(l1.name == "L1");
  CHECK(l1.size == 48 * 1024);
  CHECK(l1.ways == 12);
  CHECK(l1.line == 64);
  CHECK(l1.sets() == 64);
  CHECK(l1.policy == Policy::lru);
  CHECK_FALSE(l1.fully_associative);

  const LevelSpec l2 = parse_level_spec("L2=1M:8:64:plru");
  CHECK(l2.sets() == 2048);
  CHECK(l2.policy == Policy::plru);

  const LevelSpec ten =
      parse_level_spec("mid=1280K:10:64:fifo");  // 10-way: 2048 sets, not from a power of two
  CHECK(ten.sets() == 2048);
  CHECK(ten.policy == Policy::fifo);

  const LevelSpec odd = parse_level_spec("x=40K:10:64:random");  // 64 sets of 10 ways
  CHECK(odd.sets() == 64);

  const LevelSpec three = parse_level_spec("t=3K:1:64");  // 48 sets: not a power of two
  CHECK(three.sets() == 48);

  const LevelSpec full = parse_level_spec("tlb=4K:full:64");
  CHECK(full.fully_associative);
  CHECK(full.ways == 64);
  CHECK(full.sets() == 1);

  CHECK(parse_level_spec("big=2G:16:128").size == uint64_t{2} << 30);
  CHECK(parse_level_spec("plain=4096:4:16").size == 4096);
}

TEST_CASE("Cache specs round trip through their canonical text", "[spec]") {
  for (const char* text :
       {"L1=48K:12:64", "L2=1M:8:64:plru", "L3=8M:full:64:random", "c=4096:4:16:fifo", "d=100:1:4"}) {
    const LevelSpec s = parse_level_spec(text);
    INFO(text << " -> " << to_string(s));
    CHECK(parse_level_spec(to_string(s)) == s);
  }
  CHECK(to_string(parse_level_spec("L1=48K:12:64")) == "L1=48K:12:64:lru");
}

TEST_CASE("Bad cache specs are refused saying what is wrong", "[spec]") {
  const struct {
    const char* text;
    const char* why;
  } bad[] = {
      {"L1", "no '='"},
      {"=32K:8:64", "NAME is empty"},
      {"L 1=32K:8:64", "NAME may hold"},
      {"L1=32K:0:64", "WAYS is zero"},
      {"L1=32K:8:48", "not a power of two"},
      {"L1=32K:8:0", "not a power of two"},
      {"L1=64:2:1", "at least 2 bytes"},
      {"L1=0:8:64", "SIZE is zero"},
      {"L1=33K:64:64", "does not divide into sets"},
      {"L1=1000:1:64", "not a whole number of lines"},
      {"L1=32K:8:64:mru", "unknown POLICY"},
      {"L1=32K:8", "wrong number of fields"},
      {"L1=32K:8:64:lru:x", "wrong number of fields"},
      {"L1=abc:8:64", "not a whole number"},
      {"L1=16E:8:64", "SIZE '16E' is not a whole number of bytes, with K, M or G if any"},
      {"L1=32K:eight:64", "not a whole number"},
      {"L1=32K:-8:64", "not a whole number"},
      {"L1=99999999999999G:8:64", "exceeds"},
      {"L1=99999999999999999999K:8:64", "SIZE '99999999999999999999' is too large"},
      {"L1=32K:8:99999999999999999999", "LINE '99999999999999999999' is too large"},
      {"L1=64:2:64", "exceeds"},
      {"L1=64:1:128", "LINE is larger than SIZE"},
  };
  for (const auto& b : bad) {
    INFO(b.text);
    CHECK_THROWS_AS(parse_level_spec(b.text), SpecError);
    CHECK_THROWS_WITH(parse_level_spec(b.text), Catch::Contains(b.why) && Catch::Contains(b.text));
  }
}

TEST_CASE("Sizes take K, M and G as powers of 1024", "[spec]") {
  CHECK(parse_size("1K") == 1024);
  CHECK(parse_size("512k") == 512 * 1024);
  CHECK(parse_size("3M") == 3u << 20);
  CHECK(parse_size("1G") == uint64_t{1} << 30);
  CHECK(parse_size("17") == 17);
  CHECK_THROWS_AS(parse_size("K"), SpecError);
  CHECK_THROWS_AS(parse_size("1.5M"), SpecError);
  CHECK_THROWS_AS(parse_size(""), SpecError);
}

TEST_CASE("Sizes print back as SIZE is written", "[spec]") {
  CHECK(size_text(48 * 1024) == "48K");
  CHECK(size_text(uint64_t{3} << 20) == "3M");
  CHECK(size_text(uint64_t{1} << 40) == "1024G");
  CHECK(size_text(1536) == "1536");
  CHECK(size_text(0) == "0");
  for (uint64_t b : {uint64_t{17}, uint64_t{1280}, uint64_t{48} << 10, uint64_t{5} << 30})
    CHECK(parse_size(size_text(b)) == b);
}

TEST_CASE("State larger than the machine's memory is refused, saying how much", "[spec]") {
  CHECK_NOTHROW(check_memory(1000, "c", 1000));
  CHECK_NOTHROW(check_memory(uint64_t{1} << 50, "c", 0));  // memory unknown: no limit
  CHECK_THROWS_AS(check_memory(1001, "c", 1000), SpecError);
  CHECK_THROWS_WITH(check_memory(uint64_t{3} << 30, "cache L1=64G:1:16:lru", uint64_t{2} << 30),
                    Catch::Contains("cache L1=64G:1:16:lru: 3.0 GiB of state") &&
                        Catch::Contains("this machine's 2.0 GiB of memory"));
  // This machine's memory is known and is what the default compares with.
  const uint64_t memory = physical_memory_bytes();
  REQUIRE(memory > (uint64_t{64} << 20));
  CHECK_NOTHROW(check_memory(memory, "c"));
  CHECK_THROWS_AS(check_memory(memory + 1, "c"), SpecError);
}
