#include "raycurve/sim/trace.hpp"

#include <catch2/catch.hpp>

#include <unistd.h>
#include <zlib.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "raycurve/sim/error.hpp"
#include "raycurve/sim/sweep.hpp"
#include "sim_traces.hpp"
#include "support.hpp"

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
  // Traditional din, as DineroIV reads it: the 4-byte word holding the address.
  CHECK(t[3] == Access{0x1004, 4, AccessKind::read});
  CHECK(t[4] == Access{0x2008, 4, AccessKind::write});
  CHECK(t[5] == Access{~uint64_t{3}, 4, AccessKind::instruction});
  CHECK(t[6] == Access{~uint64_t{0}, 1, AccessKind::read});
}

TEST_CASE("din reads all that DineroIV's reader takes: capitals, every kind, extra fields", "[trace]") {
  const auto t = parse_din(
      "R 1000 4 extra fields, ignored\n"
      "W 0X2000 8\n"
      "I 400 2\n"
      "m 3000 1\n"
      "M 3001 2\n"
      "c 1000 4\n"
      "C 0 0\n"
      "v 2000 1\n"
      "V\t0\t0\n"
      "3 1003 anything\n"
      "4 2002\n"
      "5 0\n",
      "t.din");
  REQUIRE(t.size() == 12);
  CHECK(t[0] == Access{0x1000, 4, AccessKind::read});
  CHECK(t[1] == Access{0x2000, 8, AccessKind::write});
  CHECK(t[2] == Access{0x400, 2, AccessKind::instruction});
  CHECK(t[3] == Access{0x3000, 1, AccessKind::read});  // miscellaneous: a read
  CHECK(t[4] == Access{0x3001, 2, AccessKind::read});
  // A copy-back or invalidate keeps only whether its size is 0 (every line) or not (one line).
  CHECK(t[5] == Access{0x1000, 1, AccessKind::copy_back});
  CHECK(t[6] == Access{0, 0, AccessKind::copy_back});
  CHECK(t[7] == Access{0x2000, 1, AccessKind::invalidate});
  CHECK(t[8] == Access{0, 0, AccessKind::invalidate});
  CHECK(t[9] == Access{0x1000, 4, AccessKind::read});
  CHECK(t[10] == Access{0x2000, 1, AccessKind::copy_back});
  CHECK(t[11] == Access{0, 1, AccessKind::invalidate});
}

TEST_CASE("lackey output parses: loads, stores, modifies as two, valgrind's lines skipped", "[trace]") {
  const std::string text =
      "==123== Lackey, an example Valgrind tool\n"
      "==123== Command: gzip -9\n"
      "==123== \n"
      "I  0401ab70,3\n"
      " S 1fff0005a8,8\n"
      " L 04227d8,16\n"
      " M 0422a40,4\n"
      "\n"
      "--123-- a verbose line\n"
      "I  ffffffffffffffff,1\n"
      " L 10,4096\n";
  detail::LackeyParser parser{"t.lackey"};
  std::vector<Access> t;
  parser.run(text.data(), text.data() + text.size(), true, t);
  REQUIRE(t.size() == 7);
  CHECK(t[0] == Access{0x0401ab70, 3, AccessKind::instruction});
  CHECK(t[1] == Access{0x1fff0005a8, 8, AccessKind::write});
  CHECK(t[2] == Access{0x04227d8, 16, AccessKind::read});  // the size is decimal
  CHECK(t[3] == Access{0x0422a40, 4, AccessKind::read});
  CHECK(t[4] == Access{0x0422a40, 4, AccessKind::write});
  CHECK(t[5] == Access{~uint64_t{0}, 1, AccessKind::instruction});
  CHECK(t[6] == Access{0x10, 4096, AccessKind::read});
  CHECK(parser.skipped == 5);
  CHECK(parse_lackey(text, "t.lackey") == t);
  // Cut anywhere, as the streaming reader meets it at its block boundaries: the same accesses.
  for (size_t cut = 0; cut <= text.size(); ++cut) {
    detail::LackeyParser p{"t.lackey"};
    std::vector<Access> pieces;
    const char* stop = p.run(text.data(), text.data() + cut, false, pieces);
    p.run(stop, text.data() + text.size(), true, pieces);
    INFO(cut);
    CHECK(pieces == t);
    CHECK(p.skipped == 5);
  }
}

TEST_CASE("Malformed lackey lines are refused with the line and what was expected", "[trace]") {
  const struct {
    const char* text;
    const char* why;
  } bad[] = {
      {"I  10,4\nhello from the program\n",
       "t.lackey:2: 'hello from the program': expected valgrind lackey's 'I  HEXADDR,SIZE', ' L|S|M "
       "HEXADDR,SIZE' or one of valgrind's '==PID==' lines"},
      {"r 10 4\n", "t.lackey:1: 'r 10 4': expected valgrind lackey's"},
      {" L 10,4\nr 10 4\n", "(this line is din: --trace-format din)"},
      {" L 10\n", "t.lackey:1: '10': expected HEXADDR,SIZE"},
      {" L 10,4 5\n", "t.lackey:1: expected 2 fields (L HEXADDR,SIZE), got 3"},
      {" L zz,4\n", "address 'zz' is not hexadecimal"},
      {" L 0x10,4\n", "address '0x10' is not hexadecimal"},
      {" L 10,0x4\n", "size '0x4' is not a decimal number"},
      {" L 10,\n", "size '' is not a decimal number"},
      {" L 10,0\n", "size 0 not in 1..4096"},
      {" L 10,4097\n", "size 4097 not in 1..4096"},
      {" L 10000000000000000,4\n", "overflows 64 bits"},
      {" L fffffffffffffffe,4\n", "runs past the top of the address space"},
      {" L 10,4\n S 20,", "t.lackey:2: size '' is not a decimal number"},  // truncated
      {" L 10,4\n S 2", "t.lackey:2: '2': expected HEXADDR,SIZE"},         // truncated
  };
  for (const auto& b : bad) {
    INFO(b.text);
    CHECK_THROWS_AS(parse_lackey(b.text, "t.lackey"), TraceError);
    CHECK_THROWS_WITH(parse_lackey(b.text, "t.lackey"), Catch::Contains(b.why));
  }
  CHECK(parse_lackey("", "empty").empty());
}

TEST_CASE("Malformed din lines are refused with file and line", "[trace]") {
  const struct {
    const char* text;
    const char* why;
  } bad[] = {
      {"r 10 4\nx 10 4\n", "t.din:2: unknown access type 'x'"},
      {"r 10\n", "t.din:1: expected 3 fields"},
      {"0\n", "t.din:1: expected 2 fields"},
      {"r 10 4\nI  0401ab70,3\n",
       "t.din:2: expected 3 fields (KIND HEXADDR HEXSIZE), got 2; this is valgrind lackey output: "
       "--trace-format "
       "lackey"},
      {"==12== Lackey\n",
       "t.din:1: unknown access type '==12==' (expected r, w, i, m, c or v followed by HEXADDR HEXSIZE, or a "
       "label 0..5 followed by HEXADDR); this is valgrind lackey output: --trace-format lackey"},
      {"6 10\n", "t.din:1: unknown access type '6'"},
      {"rw 10 4\n", "t.din:1: unknown access type 'rw'"},
      {"c 10\n", "t.din:1: expected 3 fields"},
      {"v 10 zz\n", "size 'zz' is not hexadecimal"},
      {"r zz 4\n", "t.din:1: address 'zz' is not hexadecimal"},
      {"r 10000000000000000 4\n", "overflows 64 bits"},
      {"r 10 0\n", "t.din:1: size 0"},
      {"r 10 100000000\n", "exceeds 1000"},
      {"r 10 1001\n", "exceeds 1000"},
      {"r fffffffffffffffe 4\n", "runs past the top"},
      {"r -10 4\n", "not hexadecimal"},
  };
  for (const auto& b : bad) {
    INFO(b.text);
    CHECK_THROWS_AS(parse_din(b.text, "t.din"), TraceError);
    CHECK_THROWS_WITH(parse_din(b.text, "t.din"), Catch::Contains(b.why));
  }
  CHECK(parse_din("", "empty.din").empty());
}

namespace {

// The din grammar read plainly, line by line, as the README states it: the oracle of the test below.
// Returns the accesses, or the number of the first line that is refused.
struct DinReading {
  std::vector<Access> accesses;
  size_t bad_line = 0;  // 0: none
};

// False for what is not hexadecimal of at most 16 significant digits.
bool plain_hex(std::string f, uint64_t& v) {
  if (f.size() > 2 && f[0] == '0' && (f[1] == 'x' || f[1] == 'X')) f = f.substr(2);
  if (f.empty()) return false;
  v = 0;
  size_t significant = 0;
  for (const char c : f) {
    int d;
    if (c >= '0' && c <= '9')
      d = c - '0';
    else if (c >= 'a' && c <= 'f')
      d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      d = c - 'A' + 10;
    else
      return false;
    if (v != 0 || d != 0) ++significant;
    if (significant > 16) return false;
    v = v << 4 | uint64_t(d);
  }
  return true;
}

DinReading read_din_plainly(const std::string& text) {
  DinReading r;
  size_t number = 0;
  for (size_t start = 0; start < text.size();) {
    size_t stop = text.find('\n', start);
    if (stop == std::string::npos) stop = text.size();
    std::string line = text.substr(start, stop - start);
    start = stop + 1;
    ++number;
    line = line.substr(0, line.find('#'));
    std::vector<std::string> fields;
    std::string field;
    for (const char c : line + " ") {
      if (c == ' ' || c == '\t' || c == '\r') {
        if (!field.empty()) fields.push_back(field);
        field.clear();
      } else {
        field += c;
      }
    }
    if (fields.empty()) continue;
    std::string label = fields[0];
    for (char& c : label) c = char(std::tolower(static_cast<unsigned char>(c)));
    const std::string kinds = "rwimcv";  // DineroIV's, by its number
    const bool extended = label.size() == 1 && kinds.find(label[0]) != std::string::npos;
    const bool traditional = label.size() == 1 && label[0] >= '0' && label[0] <= '5';
    const size_t number_of_kind = extended ? kinds.find(label[0]) : traditional ? size_t(label[0] - '0') : 0;
    const bool control = number_of_kind >= 4;
    uint64_t address = 0, size = 1;
    const bool fields_right = (extended || traditional) && fields.size() >= (extended ? 3u : 2u);
    if (!fields_right || !plain_hex(fields[1], address) || (extended && !plain_hex(fields[2], size)) ||
        (!control && (size == 0 || size > 4096 || address + (size - 1) < address))) {
      r.bad_line = number;
      return r;
    }
    if (traditional) address &= ~uint64_t{3}, size = 4;
    if (control) size = extended && size == 0 ? 0 : 1;
    const AccessKind kind = number_of_kind == 0 || number_of_kind == 3 ? AccessKind::read
                            : number_of_kind == 1                      ? AccessKind::write
                            : number_of_kind == 2                      ? AccessKind::instruction
                            : number_of_kind == 4                      ? AccessKind::copy_back
                                                                       : AccessKind::invalidate;
    r.accesses.push_back({address, uint32_t(size), kind});
  }
  return r;
}

// A din line of a random shape: mostly the common "K ADDR SIZE\n" of every address length (the parser's
// vector path takes up to 15 digits with the rest of the line in 16 bytes), and some of everything else.
std::string random_din_line(std::mt19937_64& rng) {
  auto pick = [&](uint64_t n) { return uint64_t(rng() % n); };
  auto hex = [&](uint64_t v, size_t min_digits, bool upper) {
    std::string out;
    do {
      out.insert(out.begin(), (upper ? "0123456789ABCDEF" : "0123456789abcdef")[v & 15]);
      v >>= 4;
    } while (v);
    while (out.size() < min_digits) out.insert(out.begin(), '0');
    return out;
  };
  const uint64_t shape = pick(20);
  if (shape == 0) return pick(2) ? "\n" : "# a comment r 10 4\n";
  const bool extended = shape > 4;
  const unsigned digits = 1 + unsigned(pick(16));
  uint64_t address = rng() >> (64 - 4 * digits);
  // Rarely an access that is refused (size 0, over 4096 bytes, or running past the top of the address
  // space); then the rest of the text goes unread, so most lines must be good.
  const uint64_t sizes[] = {4, 1, 8, 0x40, 0xfff, 0x1000};
  uint64_t size = pick(3) ? 4 : sizes[pick(std::size(sizes))];
  if (pick(16) == 0) {
    address = ~uint64_t{0} - pick(4);
    size = pick(32) ? 1 : 4;
  }
  if (pick(256) == 0) size = pick(2) ? 0 : 0x1001;
  // Mostly r, w and i (0, 1, 2), some of DineroIV's other kinds, some in capitals.
  std::string line(1, extended ? (pick(8) ? "rwi"[pick(3)] : "mcvRWIMCV"[pick(9)])
                               : (pick(8) ? "012"[pick(3)] : "345"[pick(3)]));
  line += pick(10) ? " " : "\t ";
  if (pick(12) == 0) line += "0x";
  line += hex(address, pick(10) ? 0 : digits + pick(3), pick(6) == 0);
  if (extended) line += (pick(12) ? " " : "  ") + hex(size, pick(10) ? 0 : 1 + pick(4), pick(6) == 0);
  if (pick(15) == 0) line += pick(3) == 0 ? "\r" : pick(2) ? " # note" : " an extra field";
  return line + "\n";
}

}  // namespace

TEST_CASE("din of every shape parses as the grammar read plainly says, mutated or not", "[trace]") {
  std::mt19937_64 rng(20261217);
  const std::string alphabet = "0123456789abcdefABCDEFgxXrwi \t\r\n#\xff";
  size_t refused = 0, mutated = 0;
  for (int round = 0; round < 400; ++round) {
    std::string text;
    for (int i = 0; i < 60; ++i) text += random_din_line(rng);
    // Most rounds change a few bytes, so that lines the fast paths nearly take must be refused or
    // read as the grammar says.
    if (round % 4 != 0) {
      for (uint64_t k = 1 + rng() % 3; k-- > 0;)
        text[rng() % text.size()] = alphabet[rng() % alphabet.size()];
      ++mutated;
    }
    if (round % 7 == 0) text.pop_back();  // a last line without its newline
    const DinReading expected = read_din_plainly(text);
    INFO(text);
    if (expected.bad_line) {
      ++refused;
      CHECK_THROWS_WITH(parse_din(text, "t.din"),
                        Catch::StartsWith("t.din:" + std::to_string(expected.bad_line) + ":"));
    } else {
      CHECK(parse_din(text, "t.din") == expected.accesses);
    }
  }
  // Both outcomes occur often enough to mean something.
  CHECK(refused > 100);
  CHECK(400 - refused > 40);
  CHECK(mutated == 300);
}

TEST_CASE("A din error shows the offending field as one printable, bounded line", "[trace]") {
  const auto message = [](const std::string& text) {
    try {
      parse_din(text, "t.din");
    } catch (const TraceError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // Control bytes and bytes past ASCII are written \xNN.
  std::string m = message(std::string("r 12\x01\xffzz 4\n"));
  CHECK(m == "t.din:1: address '12\\x01\\xffzz' is not hexadecimal");
  // A field of a megabyte is cut to 40 bytes.
  for (const std::string& text :
       {"r " + std::string(size_t{1} << 20, 'f') + " 4\n", "r 10 " + std::string(size_t{1} << 20, 'g') + "\n",
        std::string(size_t{1} << 20, 'q') + " 10 4\n"}) {
    m = message(text);
    INFO(m.substr(0, 200));
    CHECK(m.size() < 200);
    CHECK(m.find("...") != std::string::npos);
  }
  // A binary trace read as din says so.
  std::ostringstream bin;
  {
    BinWriter w(bin);
    w.access(0x1000, 4, false);
  }
  m = message(bin.str());
  CHECK(m.find("this is a raycurve binary trace: --trace-format bin") != std::string::npos);
  CHECK(m.find("'RCTRACE\\x01") != std::string::npos);
  for (const char c : m) CHECK((c >= 0x20 && c < 0x7f));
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

TEST_CASE("din writer output reads back, files are read and formats detected", "[trace]") {
  const raycurve::test::ScratchDir scratch_dir("trace-files");
  const std::filesystem::path& dir = scratch_dir.path();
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
  // The text itself: DineroIV's form, lower-case hex without prefix, the extremes included; and a
  // writer's text reaches the stream by the time it is destroyed, across its 64 KiB flushes too.
  std::ostringstream text;
  {
    DinWriter w(text);
    w.access(0, 1, false);
    w.access(~uint64_t{0}, 4096, true);
    w.instruction(0xabc, 0x10);
  }
  CHECK(text.str() == "r 0 1\nw ffffffffffffffff 1000\ni abc 10\n");
  std::ostringstream many;
  {
    DinWriter w(many);
    for (uint64_t i = 0; i < 20000; ++i) w.access(0x7ffd00000000 + 4 * i, 4, i % 3 == 0);
  }
  const std::vector<Access> read = parse_din(many.str(), "many.din");
  REQUIRE(read.size() == 20000);
  CHECK(read.back() == Access{0x7ffd00000000 + 4 * 19999, 4, AccessKind::read});
  CHECK(read[3].kind == AccessKind::write);
}

namespace {

// `bytes` written to a file `name` of `dir`: its path.
std::string write_in(const raycurve::test::ScratchDir& dir, const std::string& name,
                     const std::string& bytes) {
  return raycurve::test::write_file(dir.path() / name, bytes).string();
}

// A din text of every form the readers take (extended and traditional, comments, blank lines, 0x
// prefixes, tabs, CRLF, leading zeros, upper case), one access per line but for the blank and comment
// lines, so that lines of every form straddle the reader's 1 MiB blocks.
std::string mixed_din(const std::vector<Access>& accesses) {
  std::string text;
  char buf[96];
  for (size_t i = 0; i < accesses.size(); ++i) {
    const Access& a = accesses[i];
    const char label = "rwi"[int(a.kind)];
    const auto address = static_cast<unsigned long long>(a.address);
    switch (i % 9) {
      case 0:
        std::snprintf(buf, sizeof buf, "# line %zu\n%c %llx %x\n", i, label, address, a.size);
        break;
      case 1:
        std::snprintf(buf, sizeof buf, "%c 0x%llX %X\r\n", label, address, a.size);
        break;
      case 2:
        std::snprintf(buf, sizeof buf, "%c\t%llx   %x  # comment\n\n", label, address, a.size);
        break;
      case 3:
        std::snprintf(buf, sizeof buf, "%c 000000000000000000%llx 000%x\n", label, address, a.size);
        break;
      default:
        std::snprintf(buf, sizeof buf, "%c %llx %x\n", label, address, a.size);
        break;
    }
    text += buf;
  }
  return text;
}

}  // namespace

TEST_CASE("The streaming reader equals parsing the whole file, across block boundaries", "[trace]") {
  using raycurve::sim::testing::random_trace;
  using raycurve::sim::testing::ray_trace;
  std::vector<Access> accesses = ray_trace(400, 11);
  const std::vector<Access> random = random_trace(60000, ~uint64_t{0} - 5000, 12);
  accesses.insert(accesses.end(), random.begin(), random.end());
  const raycurve::test::ScratchDir dir("trace-stream-1");

  const std::string text = mixed_din(accesses);
  REQUIRE(text.size() > 3 * (size_t{1} << 20));
  const std::string din = write_in(dir, "t.din", text);
  CHECK(parse_din(text, "t.din") == accesses);
  CHECK(read_trace(din, TraceFormat::din) == accesses);
  // Traditional lines and a last line without its newline.
  std::string traditional;
  std::vector<Access> expected;
  for (uint64_t i = 0; i < 150000; ++i) {
    char line[32];
    std::snprintf(line, sizeof line, "%d %llx\n", int(i % 3), static_cast<unsigned long long>(i * 64));
    traditional += line;
    expected.push_back({i * 64, 4, AccessKind(i % 3)});
  }
  traditional += "1 ffff";
  expected.push_back({0xfffc, 4, AccessKind::write});
  CHECK(read_trace(write_in(dir, "t2.din", traditional), TraceFormat::din, true) == expected);
  {
    TraceReader din_reader(din, TraceFormat::din);
    size_t largest = 0;
    for (const std::vector<Access>* block = &din_reader.next(); !block->empty(); block = &din_reader.next())
      largest = std::max(largest, block->size());
    CHECK(largest == TraceReader::kMaxAccesses);
  }

  std::ostringstream out;
  {
    BinWriter w(out);
    for (int pass = 0; pass < 4; ++pass)
      for (const Access& a : accesses) w.put(a.address, a.size, a.kind);
  }
  const std::string bin = write_in(dir, "t.bin", out.str());
  REQUIRE(out.str().size() > 2 * (size_t{1} << 20));
  TraceReader reader(bin, TraceFormat::din, true);
  CHECK(reader.format() == TraceFormat::bin);
  std::vector<Access> back;
  size_t blocks = 0, largest = 0;
  for (;;) {
    const std::vector<Access>& block = reader.next();
    if (block.empty()) break;
    back.insert(back.end(), block.begin(), block.end());
    ++blocks;
    largest = std::max(largest, block.size());
  }
  // Blocks of at most kMaxAccesses: a 1 MiB block of the file holds more records than that.
  CHECK(blocks >= 3);
  CHECK(largest == TraceReader::kMaxAccesses);
  REQUIRE(back.size() == 4 * accesses.size());
  for (int pass = 0; pass < 4; ++pass)
    CHECK(std::equal(accesses.begin(), accesses.end(), back.begin() + pass * ptrdiff_t(accesses.size())));
  CHECK(reader.next().empty());  // and stays at the end
  CHECK(reader.bytes_read() == out.str().size());
}

TEST_CASE("The streaming reader names the line or byte of an error past its first block", "[trace]") {
  const raycurve::test::ScratchDir dir("trace-stream-2");
  std::string text;
  for (int i = 0; i < 250000; ++i) text += "r " + std::to_string(1000 + i) + " 4\n";
  REQUIRE(text.size() > 2 * (size_t{1} << 20));
  CHECK_THROWS_WITH(read_trace(write_in(dir, "bad.din", text + "r zz 4\n"), TraceFormat::din),
                    Catch::Contains("bad.din:250001: address 'zz' is not hexadecimal"));
  CHECK_THROWS_WITH(read_trace(write_in(dir, "zero.din", text + "\n# x\nw 10 0"), TraceFormat::din),
                    Catch::Contains("zero.din:250003: size 0"));
  CHECK_THROWS_WITH(
      read_trace(write_in(dir, "long.din", text + "#" + std::string(size_t{1} << 20, 'x') + "\n"),
                 TraceFormat::din),
      Catch::Contains("long.din:250001: line longer than 1048576 bytes"));

  std::ostringstream out;
  {
    BinWriter w(out);
    for (uint64_t i = 0; i < 800000; ++i) w.put(i * 4096, 4, AccessKind::read);
  }
  const std::string good = out.str();
  REQUIRE(good.size() > 2 * (size_t{1} << 20));
  CHECK(read_trace(write_in(dir, "good.bin", good), TraceFormat::bin).size() == 800000);
  CHECK_THROWS_WITH(read_trace(write_in(dir, "tag.bin", good + std::string("\x08\x00", 2)), TraceFormat::bin),
                    Catch::Contains("tag.bin: byte " + std::to_string(good.size()) + ": bad record tag 8"));
  CHECK_THROWS_WITH(read_trace(write_in(dir, "cut.bin", good + std::string("\x04\x02", 2)), TraceFormat::bin),
                    Catch::Contains("cut.bin: byte " + std::to_string(good.size()) + ": record truncated"));
  CHECK_THROWS_WITH(read_trace(write_in(dir, "nomagic.bin", good.substr(1)), TraceFormat::bin),
                    Catch::Contains("not a raycurve binary trace"));
  CHECK(read_trace(write_in(dir, "empty.bin", std::string(kBinMagic)), TraceFormat::din, true).empty());
  CHECK(read_trace(write_in(dir, "empty.din", ""), TraceFormat::din, true).empty());
}

TEST_CASE("replay sends a trace's data accesses in batches, equal to one at a time", "[trace]") {
  using namespace raycurve::sim::testing;
  std::vector<Access> trace = ray_trace(50, 21);
  for (size_t i = 0; i < trace.size(); i += 37) trace[i].kind = AccessKind::write;
  for (size_t i = 5; i < trace.size(); i += 101) trace[i].kind = AccessKind::instruction;
  const std::vector<Access> mixed = unaligned_trace(5000, 22);
  trace.insert(trace.end(), mixed.begin(), mixed.end());
  uint64_t data = 0;
  for (const Access& a : trace) data += a.kind != AccessKind::instruction;

  for (const Inclusion inclusion : {Inclusion::non_inclusive, Inclusion::inclusive, Inclusion::exclusive}) {
    HierarchyOptions o;
    o.inclusion = inclusion;
    const std::vector<LevelSpec> levels = {parse_level_spec("L1=2K:4:32"), parse_level_spec("L2=16K:8:32")};
    Hierarchy batched(levels, o), one(levels, o);
    CHECK(raycurve::sim::replay(batched, trace) == data);
    testing::replay(one, trace);
    for (size_t l = 0; l < levels.size(); ++l) CHECK(batched.stats(l) == one.stats(l));
  }
  LruSweep batched(parse_sweep("sizes=1K..16K,ways=1,2,4,line=16")),
      one(parse_sweep("sizes=1K..16K,ways=1,2,4,line=16"));
  raycurve::sim::replay(batched, trace);
  testing::replay(one, trace);
  const auto a = batched.results(), b = one.results();
  REQUIRE(a.size() == b.size());
  for (size_t i = 0; i < a.size(); ++i) CHECK(a[i].misses == b[i].misses);
  CHECK(raycurve::sim::replay(one, std::span<const Access>()) == 0);

  // What the sink is given, in order: every data access once, reads in batches of one size.
  struct Recorder final : AccessSink {
    std::vector<Access> got;
    size_t batches = 0, largest = 0;
    void access(uint64_t address, uint32_t size, bool write) override {
      got.push_back({address, size, write ? AccessKind::write : AccessKind::read});
    }
    void reads(const uint64_t* addresses, size_t n, uint32_t size) override {
      ++batches;
      largest = std::max(largest, n);
      for (size_t i = 0; i < n; ++i) got.push_back({addresses[i], size, AccessKind::read});
    }
  } recorder;
  CHECK(raycurve::sim::replay(recorder, trace) == data);
  std::vector<Access> expected;
  for (const Access& x : trace)
    if (x.kind != AccessKind::instruction) expected.push_back(x);
  CHECK(recorder.got == expected);
  CHECK(recorder.largest <= 256);
  CHECK(recorder.batches < data / 4);
  // Reads alone, of one size: full batches of 256.
  std::vector<Access> reads = ray_trace(50, 23);
  for (Access& x : reads) x = {x.address, 4, AccessKind::read};
  Recorder plain;
  CHECK(raycurve::sim::replay(plain, reads) == reads.size());
  CHECK(plain.got == reads);
  CHECK(plain.largest == 256);
  CHECK(plain.batches == (reads.size() + 255) / 256);
  // Reads alone whose size changes after runs of 1..9, at any place within four.
  raycurve::SplitMix64 r(24);
  std::vector<Access> sized;
  while (sized.size() < 20000) {
    const uint32_t size = uint32_t(1) << r.below(4);
    for (uint64_t k = 1 + r.below(9); k > 0; --k) sized.push_back({r.below(1 << 20), size, AccessKind::read});
  }
  Recorder runs;
  CHECK(raycurve::sim::replay(runs, sized) == sized.size());
  CHECK(runs.got == sized);
}

namespace {

std::string gzip(const std::string& bytes, const std::filesystem::path& path) {
  gzFile f = gzopen(path.c_str(), "wb");
  REQUIRE(f != nullptr);
  REQUIRE(gzwrite(f, bytes.data(), unsigned(bytes.size())) == int(bytes.size()));
  gzclose(f);
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST_CASE("Compressed traces read as they are, damaged ones are refused", "[trace]") {
  const raycurve::test::ScratchDir dir("trace-stream-3");
  const std::vector<Access> accesses = raycurve::sim::testing::ray_trace(300, 31);
  const std::string text = mixed_din(accesses);
  const std::string packed = gzip(text, dir.path() / "t.din.gz");
  CHECK(packed.size() < text.size() / 4);
  CHECK(read_trace((dir.path() / "t.din.gz").string(), TraceFormat::din) == accesses);
  std::ostringstream out;
  {
    BinWriter w(out);
    for (const Access& a : accesses) w.put(a.address, a.size, a.kind);
  }
  gzip(out.str(), dir.path() / "t.bin.gz");
  CHECK(read_trace((dir.path() / "t.bin.gz").string(), TraceFormat::din, true) == accesses);

  // Cut short, and a flipped byte in the compressed data: a read error naming the file, not a short trace.
  CHECK_THROWS_WITH(
      read_trace(write_in(dir, "cut.din.gz", packed.substr(0, packed.size() / 2)), TraceFormat::din),
      Catch::Contains("cut.din.gz: read error"));
  std::string damaged = packed;
  for (size_t i = damaged.size() / 3; i < damaged.size() / 3 + 64; ++i) damaged[i] = char(damaged[i] ^ 0x5a);
  CHECK_THROWS_AS(read_trace(write_in(dir, "bad.din.gz", damaged), TraceFormat::din), TraceError);
}

namespace {

// Every block of a reader, in order.
template <typename Reader>
std::vector<std::vector<Access>> blocks_of(Reader& reader) {
  std::vector<std::vector<Access>> out;
  for (const std::vector<Access>* b = &reader.next(); !b->empty(); b = &reader.next()) out.push_back(*b);
  return out;
}

}  // namespace

TEST_CASE("Reading ahead on a thread gives the streaming reader's blocks, errors in their place", "[trace]") {
  // On a thread of its own, and in the caller's thread (what it does where the process has one CPU).
  const auto threading = GENERATE(ReadAhead::Threading::always, ReadAhead::Threading::never);
  using raycurve::sim::testing::ray_trace;
  const raycurve::test::ScratchDir dir("trace-stream-4");
  const std::vector<Access> accesses = ray_trace(300, 5);
  std::ostringstream out;
  {
    BinWriter w(out);
    for (int pass = 0; pass < 6; ++pass)
      for (const Access& a : accesses) w.put(a.address, a.size, a.kind);
  }
  const std::string bin = write_in(dir, "t.bin", out.str());
  const std::string din = write_in(dir, "t.din", mixed_din(accesses));
  for (const std::string& path : {bin, din}) {
    TraceReader plain(path, TraceFormat::din, true);
    const auto expected = blocks_of(plain);
    REQUIRE(expected.size() > 2 * ReadAhead::kSlots);  // the thread runs ahead and waits for the caller
    ReadAhead ahead(path, TraceFormat::din, true, threading);
    CHECK(ahead.threaded() == (threading == ReadAhead::Threading::always));
    CHECK(ahead.format() == plain.format());
    uint64_t offset = 0;
    size_t i = 0;
    for (const std::vector<Access>* b = &ahead.next(); !b->empty(); b = &ahead.next(), ++i) {
      REQUIRE(i < expected.size());
      CHECK(*b == expected[i]);
      CHECK(ahead.file_offset() >= offset);  // progress never runs backwards
      offset = ahead.file_offset();
    }
    CHECK(i == expected.size());
    CHECK(offset == std::filesystem::file_size(path));
    CHECK(ahead.next().empty());  // and stays at the end
    CHECK(ahead.next().empty());
    CHECK(ahead.busy_seconds() > 0);
  }

  // An error past the first blocks: every block before it is given, then the error, then the error again.
  std::string text;
  for (int i = 0; i < 250000; ++i) text += "r " + std::to_string(1000 + i) + " 4\n";
  const std::string bad = write_in(dir, "bad.din", text + "r zz 4\nr 10 4\n");
  TraceReader plain(bad, TraceFormat::din);
  size_t before = 0;
  try {
    for (const std::vector<Access>* b = &plain.next(); !b->empty(); b = &plain.next()) before += b->size();
  } catch (const TraceError&) {
  }
  REQUIRE(before > 0);
  ReadAhead ahead(bad, TraceFormat::din, false, threading);
  size_t given = 0;
  std::string message;
  try {
    for (const std::vector<Access>* b = &ahead.next(); !b->empty(); b = &ahead.next()) given += b->size();
  } catch (const TraceError& e) {
    message = e.what();
  }
  CHECK(given == before);
  CHECK(message.find("bad.din:250001: address 'zz' is not hexadecimal") != std::string::npos);
  CHECK_THROWS_WITH(ahead.next(), Catch::Contains("bad.din:250001"));

  // Opening fails in the constructor, in the caller's thread.
  CHECK_THROWS_WITH(ReadAhead((dir.path() / "missing.din").string(), TraceFormat::din, false, threading),
                    Catch::Contains("missing.din: cannot open"));
  // Left early, or never asked, the reader stops its thread (the test would hang otherwise).
  for (int taken = 0; taken < 3; ++taken) {
    ReadAhead early(bin, TraceFormat::bin, false, threading);
    for (int k = 0; k < taken; ++k) CHECK_FALSE(early.next().empty());
  }
  ReadAhead empty(write_in(dir, "empty.bin", std::string(kBinMagic)), TraceFormat::bin, false, threading);
  CHECK(empty.next().empty());
  CHECK(empty.next().empty());
  CHECK(empty.file_offset() == 0);
}

TEST_CASE("A lackey trace streams across blocks, is detected, and counts valgrind's lines", "[trace]") {
  const raycurve::test::ScratchDir dir("trace-stream-5");
  std::string text = "==42== Lackey, an example Valgrind tool\n==42== \n";
  std::vector<Access> expected;
  uint64_t valgrind_lines = 2;
  for (uint64_t i = 0; i < 200000; ++i) {
    char line[48];
    const uint64_t address = 0x1fff000000 + i * 24;
    const uint32_t size = 1 + uint32_t(i % 9) * 2;
    const char kinds[] = {'I', 'L', 'S', 'M'};
    const char kind = kinds[i % 4];
    if (kind != 'I')
      std::snprintf(line, sizeof line, " %c %llx,%u\n", kind, static_cast<unsigned long long>(address), size);
    else
      std::snprintf(line, sizeof line, "I  %08llx,%u\n", static_cast<unsigned long long>(address), size);
    text += line;
    const AccessKind k = kind == 'I'   ? AccessKind::instruction
                         : kind == 'S' ? AccessKind::write
                                       : AccessKind::read;
    expected.push_back({address, size, k});
    if (kind == 'M') expected.push_back({address, size, AccessKind::write});
    if (i % 50000 == 7) {
      text += "==42== a message in the middle\n";
      ++valgrind_lines;
    }
  }
  REQUIRE(text.size() > 3 * (size_t{1} << 20));
  const std::string path = write_in(dir, "t.lackey", text);
  CHECK(read_trace(path, TraceFormat::lackey) == expected);
  CHECK(read_trace(path, TraceFormat::din, true) == expected);  // detected from its first line
  for (const auto threading : {ReadAhead::Threading::always, ReadAhead::Threading::never}) {
    ReadAhead reader(path, TraceFormat::din, true, threading);
    CHECK(reader.format() == TraceFormat::lackey);
    std::vector<Access> got;
    for (;;) {
      const auto& block = reader.next();
      if (block.empty()) break;
      got.insert(got.end(), block.begin(), block.end());
    }
    CHECK(got == expected);
    CHECK(reader.skipped_lines() == valgrind_lines);
  }
  // A line of lackey's form first, with no valgrind header, is detected too; din stays din.
  CHECK(TraceReader(write_in(dir, "bare.lackey", " L 10,4\n"), TraceFormat::din, true).format() ==
        TraceFormat::lackey);
  CHECK(TraceReader(write_in(dir, "t.din", "r 10 4\n"), TraceFormat::din, true).format() == TraceFormat::din);
  // An error past the first block names its line.
  const std::string bad = write_in(dir, "bad.lackey", text + " L 10,4\nI  oops\n");
  const size_t lines = size_t(std::count(text.begin(), text.end(), '\n'));
  CHECK_THROWS_WITH(read_trace(bad, TraceFormat::lackey),
                    bad + ":" + std::to_string(lines + 2) + ": 'oops': expected HEXADDR,SIZE");
}

TEST_CASE("replay applies copy-backs and invalidates in their place and counts them apart", "[trace]") {
  struct Recorder final : AccessSink {
    std::vector<std::string> seen;
    void access(uint64_t a, uint32_t s, bool w) override {
      seen.push_back((w ? "w " : "r ") + std::to_string(a) + " " + std::to_string(s));
    }
    void copy_back(uint64_t a, bool all) override {
      seen.push_back("c " + std::to_string(a) + (all ? " all" : ""));
    }
    void invalidate(uint64_t a, bool all) override {
      seen.push_back("v " + std::to_string(a) + (all ? " all" : ""));
    }
  } rec;
  const auto trace = parse_din("r 10 4\nr 14 4\nc 10 1\nw 20 4\ni 30 4\nv 0 0\nr 10 4\n", "t.din");
  uint64_t control = 0;
  CHECK(raycurve::sim::replay(rec, trace, &control) == 4);
  CHECK(control == 2);
  CHECK(rec.seen == std::vector<std::string>{"r 16 4", "r 20 4", "c 16", "w 32 4", "v 0 all", "r 16 4"});
  CHECK(after_data_accesses(trace, 0) == 0);
  CHECK(after_data_accesses(trace, 2) == 2);
  CHECK(after_data_accesses(trace, 3) == 4);  // past the copy-back, to the write
  CHECK(after_data_accesses(trace, 4) == trace.size());
  CHECK(after_data_accesses(trace, 9) == trace.size());
  // A sink with no lines refuses them; the binary writer cannot hold them.
  struct Plain final : AccessSink {
    void access(uint64_t, uint32_t, bool) override {}
  } plain;
  CHECK_THROWS_AS(raycurve::sim::replay(plain, trace), SpecError);
  std::ostringstream out;
  BinWriter bin(out);
  CHECK_THROWS_AS(bin.put(0, 0, AccessKind::invalidate), SpecError);
}
