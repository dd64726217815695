#include "raycurve/sim/trace.hpp"

#include <array>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>

#include <unistd.h>
#include <zlib.h>

#if defined(__SSE2__) && defined(__x86_64__)
#include <emmintrin.h>
#endif

#include "raycurve/sim/error.hpp"
#include "raycurve/text.hpp"

namespace raycurve::sim {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

// Hex digit values; 0xff for anything else.
constexpr auto kHexDigit = [] {
  std::array<uint8_t, 256> t{};
  t.fill(0xff);
  for (int c = 0; c < 10; ++c) t['0' + c] = uint8_t(c);
  for (int c = 0; c < 6; ++c) t['a' + c] = t['A' + c] = uint8_t(10 + c);
  return t;
}();

// Parses hex (optional 0x prefix) of at most 16 digits; false on anything else.
bool parse_hex(std::string_view s, uint64_t& v, bool& overflow) {
  overflow = false;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) s.remove_prefix(2);
  if (s.empty()) return false;
  while (s.size() > 1 && s[0] == '0') s.remove_prefix(1);
  if (s.size() > 16) {
    for (char c : s)
      if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
    overflow = true;
    return false;
  }
  v = 0;
  for (char c : s) {
    const uint8_t d = kHexDigit[uint8_t(c)];
    if (d > 15) return false;
    v = v << 4 | d;
  }
  return true;
}

// Appends an access, its fields stored one by one into the vector: an Access built beside it and copied in
// is read back as 16 bytes from the three smaller stores that made it, which stalls store forwarding.
inline void put(std::vector<Access>& out, uint64_t address, uint32_t size, AccessKind kind) {
  Access& x = out.emplace_back();
  x.address = address;
  x.size = size;
  x.kind = kind;
}

#if defined(__SSE2__) && defined(__x86_64__)
// The fields after a line's kind in 16 bytes at q: the address's hex digits (1..15), then where Sized the
// separator Sep and the size's digits (1..4; hex, or decimal where Decimal), then the newline, all within
// the 16 bytes. Found and converted without a loop over the address's digits; false for anything else
// (the scalar path then decides).
template <bool Sized, char Sep, bool Decimal>
inline bool fields16(const char* q, uint64_t& address, uint64_t& size, unsigned& length) {
  const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
  auto in = [](__m128i v, char lo, char hi) {
    return _mm_and_si128(_mm_cmpgt_epi8(v, _mm_set1_epi8(char(lo - 1))),
                         _mm_cmplt_epi8(v, _mm_set1_epi8(char(hi + 1))));
  };
  const __m128i lower = _mm_or_si128(c, _mm_set1_epi8(0x20));
  const uint32_t hex = uint32_t(_mm_movemask_epi8(_mm_or_si128(in(c, '0', '9'), in(lower, 'a', 'f'))));
  const unsigned n = unsigned(std::countr_zero(~hex));  // the address's digits
  if (n == 0 || n >= 16 || q[n] != (Sized ? Sep : '\n')) return false;
  // Each byte's digit value (c & 15, plus 9 for a letter), two digits to a byte, the 16 as one number.
  const __m128i low4 = _mm_set1_epi8(0x0f);
  const __m128i letter = _mm_and_si128(_mm_srli_epi16(c, 6), _mm_set1_epi8(0x01));
  const __m128i nibble = _mm_and_si128(
      _mm_add_epi8(_mm_and_si128(c, low4), _mm_add_epi8(letter, _mm_slli_epi16(letter, 3))), low4);
  const __m128i pairs = _mm_and_si128(_mm_or_si128(_mm_slli_epi16(nibble, 4), _mm_srli_epi16(nibble, 8)),
                                      _mm_set1_epi16(0x00ff));
  const uint64_t digits = __builtin_bswap64(uint64_t(_mm_cvtsi128_si64(_mm_packus_epi16(pairs, pairs))));
  address = digits >> (4 * (16 - n));
  if constexpr (!Sized) {
    size = 1;
    length = n + 1;
    return true;
  }
  const unsigned m = unsigned(std::countr_zero(~(hex >> (n + 1))));  // the size's digits
  const unsigned newline = n + 1 + m;
  if (m == 0 || m > 4 || newline >= 16 || q[newline] != '\n') return false;
  if constexpr (Decimal) {
    size = 0;
    for (unsigned k = n + 1; k < newline; ++k) {
      const unsigned d = unsigned(q[k] - '0');
      if (d > 9) return false;
      size = size * 10 + d;
    }
  } else {
    size = (digits >> (4 * (16 - newline))) & ((uint64_t{1} << (4 * m)) - 1);
  }
  length = newline + 1;
  return true;
}
#endif

// The same fields digit by digit, where the 16 bytes do not hold them (or are not there to read).
inline bool din_fields(const char* q, const char* end, bool extended, uint64_t& address, uint64_t& size,
                       unsigned& length) {
  const char* const start = q;
  address = 0;
  const char* digits = q;
  for (uint8_t d; q < end && (d = kHexDigit[uint8_t(*q)]) < 16; ++q) address = address << 4 | d;
  if (q == digits || q - digits > 16 || q == end) return false;
  size = 1;
  if (extended) {
    if (*q++ != ' ') return false;
    size = 0;
    digits = q;
    for (uint8_t d; q < end && (d = kHexDigit[uint8_t(*q)]) < 16 && q - digits < 4; ++q) size = size << 4 | d;
    if (q == digits || q == end) return false;
  }
  if (*q != '\n') return false;
  length = unsigned(q + 1 - start);
  return true;
}

// The common line, "r|w|i HEX HEX\n" or "0|1|2 HEX\n" with single spaces and no prefix or comment, when it
// is also valid: appended to `out`, and p moved past its newline. Anything else, wrong or unusual, is left
// to the general parser, which says what is wrong.
inline bool fast_line(const char*& p, const char* end, std::vector<Access>& out) {
  const char* q = p;
  if (end - q < 4 || q[1] != ' ') return false;
  uint8_t kind;
  bool extended = true;
  switch (q[0]) {
    case 'r':
      kind = 0;
      break;
    case 'w':
      kind = 1;
      break;
    case 'i':
      kind = 2;
      break;
    case '0':
    case '1':
    case '2':
      kind = uint8_t(q[0] - '0');
      extended = false;
      break;
    default:
      return false;
  }
  q += 2;
  uint64_t address, size;
  unsigned length;
#if defined(__SSE2__) && defined(__x86_64__)
  const bool found = (end - q >= 16 && (extended ? fields16<true, ' ', false>(q, address, size, length)
                                                 : fields16<false, ' ', false>(q, address, size, length))) ||
                     din_fields(q, end, extended, address, size, length);
#else
  const bool found = din_fields(q, end, extended, address, size, length);
#endif
  if (!found || size == 0 || size > kMaxAccessBytes || address + (size - 1) < address) return false;
  if (!extended) {  // DineroIV's traditional din: the word holding the address
    address &= ~uint64_t{3};
    size = 4;
  }
  put(out, address, uint32_t(size), AccessKind(kind));
  p = q + length;
  return true;
}

// The common lackey line, "I  HEX,DEC\n" or " L|S|M HEX,DEC\n", when it is also valid: appended to
// `out` (an M as a read and a write), and p moved past its newline. Anything else is left to the general
// parser.
inline bool fast_lackey_line(const char*& p, const char* end, std::vector<Access>& out) {
  const char* q = p;
  if (end - q < 6 || q[2] != ' ') return false;
  AccessKind kind;
  bool modify = false;
  if (q[0] == 'I' && q[1] == ' ')
    kind = AccessKind::instruction;
  else if (q[0] != ' ')
    return false;
  else if (q[1] == 'L')
    kind = AccessKind::read;
  else if (q[1] == 'S')
    kind = AccessKind::write;
  else if (q[1] == 'M')
    kind = AccessKind::read, modify = true;
  else
    return false;
  q += 3;
  uint64_t address, size;
  unsigned length;
#if defined(__SSE2__) && defined(__x86_64__)
  if (end - q < 16 || !fields16<true, ',', true>(q, address, size, length)) return false;
#else
  return false;
#endif
  if (size == 0 || size > kMaxAccessBytes || address + (size - 1) < address) return false;
  put(out, address, uint32_t(size), kind);
  if (modify) put(out, address, uint32_t(size), AccessKind::write);
  p = q + length;
  return true;
}

// The kind of a din label: extended (r w i m c v, either case) or traditional (0..5, DineroIV's access
// types), by its character; 0xff for anything else.
constexpr auto kDinLabel = [] {
  std::array<uint8_t, 256> t{};
  t.fill(0xff);
  const auto kinds = [&](const char* labels, AccessKind kind) {
    for (const char* c = labels; *c; ++c) t[uint8_t(*c)] = uint8_t(kind);
  };
  kinds("rRmM03", AccessKind::read);
  kinds("wW1", AccessKind::write);
  kinds("iI2", AccessKind::instruction);
  kinds("cC4", AccessKind::copy_back);
  kinds("vV5", AccessKind::invalidate);
  return t;
}();

// A din label's kind, and whether it is an extended one; false for anything else.
bool din_label(std::string_view label, AccessKind& kind, bool& extended) {
  if (label.size() != 1 || kDinLabel[uint8_t(label[0])] == 0xff) return false;
  kind = AccessKind(kDinLabel[uint8_t(label[0])]);
  extended = label[0] > '9';
  return true;
}

// Splits a line at spaces and tabs (and a '\r' before the newline) into up to `max` fields; returns how
// many there are in all.
size_t split_fields(std::string_view line, std::string_view* fields, size_t max) {
  size_t count = 0;
  for (size_t i = 0; i < line.size();) {
    while (i < line.size() && is_space(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) {
      if (count < max) fields[count] = line.substr(start, i - start);
      ++count;
    }
  }
  return count;
}

// Whether a line is one of valgrind's own ("==PID== ...", "--PID-- ...", "**PID** ...").
bool valgrind_line(std::string_view line) {
  if (line.size() < 5) return false;
  const char mark = line[0];
  if ((mark != '=' && mark != '-' && mark != '*') || line[1] != mark) return false;
  size_t i = 2;
  while (i < line.size() && line[i] >= '0' && line[i] <= '9') ++i;
  return i > 2 && i + 1 < line.size() && line[i] == mark && line[i + 1] == mark;
}

// Whether a line has lackey's form ("I  ADDR,SIZE", " L ADDR,SIZE" ...), for the hint in din's messages.
bool lackey_form(std::string_view line) {
  std::string_view f[3];
  const size_t n = split_fields(line, f, 3);
  return n == 2 && f[0].size() == 1 && std::string_view("ILSM").find(f[0][0]) != std::string_view::npos &&
         f[1].find(',') != std::string_view::npos;
}

// One din line of any form (without its newline): false for a blank or comment line.
bool parse_line(std::string_view line, const std::string& name, size_t line_no, Access& a) {
  if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
  std::string_view fields[3];
  const size_t count = split_fields(line, fields, 3);
  if (count == 0) return false;
  auto fail = [&](const std::string& why) {
    return TraceError(name + ":" + std::to_string(line_no) + ": " + why);
  };
  const std::string_view label = fields[0];
  a = Access{0, 1, AccessKind::read};
  bool extended = true;
  if (!din_label(label, a.kind, extended)) {
    std::string hint;
    if (line.substr(0, kBinMagic.size()) == kBinMagic)
      hint = "; this is a raycurve binary trace: --trace-format bin";
    else if (valgrind_line(line) || lackey_form(line))
      hint = "; this is valgrind lackey output: --trace-format lackey";
    throw fail("unknown access type '" + shown(label) +
               "' (expected r, w, i, m, c or v followed by HEXADDR HEXSIZE, or a label 0..5 followed by "
               "HEXADDR)" +
               hint);
  }
  const size_t expected = extended ? 3 : 2;
  if (count < expected)
    throw fail("expected " + std::to_string(expected) + " fields (" +
               (expected == 3 ? "KIND HEXADDR HEXSIZE" : "LABEL HEXADDR") + "), got " +
               std::to_string(count) +
               (lackey_form(line) ? "; this is valgrind lackey output: --trace-format lackey" : ""));
  bool overflow = false;
  if (!parse_hex(fields[1], a.address, overflow))
    throw fail(
        overflow ? "address " + shown(fields[1]) + " overflows 64 bits"
                 : "address '" + shown(fields[1]) + "' is not hexadecimal" +
                       (lackey_form(line) ? "; this is valgrind lackey output: --trace-format lackey" : ""));
  const bool control = a.kind == AccessKind::copy_back || a.kind == AccessKind::invalidate;
  if (!extended) {  // DineroIV's traditional din: the word holding the address
    a.address &= ~uint64_t{3};
    a.size = control ? 1 : 4;
    return true;
  }
  uint64_t size = 0;
  if (!parse_hex(fields[2], size, overflow))
    throw fail(overflow ? "size " + shown(fields[2]) + " overflows"
                        : "size '" + shown(fields[2]) + "' is not hexadecimal");
  if (control) {  // only whether the size is 0 (every line) matters
    a.size = size != 0 ? 1 : 0;
    return true;
  }
  if (size == 0) throw fail("size 0: an access covers at least one byte");
  if (size > kMaxAccessBytes)
    throw fail("size " + shown(fields[2]) + " exceeds 1000 (4096 bytes, the most one access may span)");
  a.size = uint32_t(size);
  if (a.address + (a.size - 1) < a.address)
    throw fail("access at " + shown(fields[1]) + " runs past the top of the address space");
  return true;
}

// One lackey line (without its newline); false for valgrind's own lines and blank ones. An M line is
// two accesses: `modify` is set for it.
bool parse_lackey_line(std::string_view line, const std::string& name, size_t line_no, Access& a,
                       bool& modify) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (valgrind_line(line)) return false;
  std::string_view fields[3];
  const size_t count = split_fields(line, fields, 3);
  if (count == 0) return false;
  auto fail = [&](const std::string& why) {
    return TraceError(name + ":" + std::to_string(line_no) + ": " + why);
  };
  const std::string expected =
      "expected valgrind lackey's 'I  HEXADDR,SIZE', ' L|S|M HEXADDR,SIZE' or one of valgrind's '==PID==' "
      "lines";
  const std::string_view label = fields[0];
  modify = false;
  if (label == "I")
    a.kind = AccessKind::instruction;
  else if (label == "L")
    a.kind = AccessKind::read;
  else if (label == "S")
    a.kind = AccessKind::write;
  else if (label == "M")
    a.kind = AccessKind::read, modify = true;
  else {
    AccessKind k;
    bool extended;
    std::string why = shown(line.substr(0, 40));
    why.insert(0, 1, '\'');
    why.append("': ").append(expected);
    if (din_label(label, k, extended)) why.append(" (this line is din: --trace-format din)");
    throw fail(why);
  }
  if (count != 2)
    throw fail("expected 2 fields (" + std::string(label) + " HEXADDR,SIZE), got " + std::to_string(count));
  const std::string_view value = fields[1];
  const size_t comma = value.find(',');
  if (comma == std::string_view::npos) throw fail("'" + shown(value) + "': expected HEXADDR,SIZE");
  bool overflow = false;
  const std::string_view address = value.substr(0, comma), size = value.substr(comma + 1);
  if (address.substr(0, 2) == "0x" || !parse_hex(address, a.address, overflow))
    throw fail(overflow ? "address " + shown(address) + " overflows 64 bits"
                        : "address '" + shown(address) + "' is not hexadecimal");
  uint64_t bytes = 0;
  const auto [end, ec] = std::from_chars(size.data(), size.data() + size.size(), bytes);
  if (size.empty() || ec != std::errc() || end != size.data() + size.size())
    throw fail("size '" + shown(size) + "' is not a decimal number");
  if (bytes == 0 || bytes > kMaxAccessBytes) throw fail("size " + std::string(size) + " not in 1..4096");
  a.size = uint32_t(bytes);
  if (a.address + (a.size - 1) < a.address)
    throw fail("access at " + shown(address) + " runs past the top of the address space");
  return true;
}

}  // namespace

namespace detail {

namespace {

// The loop of both text parsers: a line through `fast` where it takes it (the common form, appended and
// passed over), else the whole line, without its newline, through `slow`.
template <class Fast, class Slow>
const char* run_lines(const char* p, const char* end, bool final, std::vector<Access>& out, size_t limit,
                      size_t& line_no, Fast fast, Slow slow) {
  while (p < end && out.size() < limit) {
    if (fast(p, end, out)) {
      ++line_no;
      continue;
    }
    const char* newline = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
    if (!newline && !final) return p;
    const char* line_end = newline ? newline : end;
    ++line_no;
    slow(std::string_view(p, size_t(line_end - p)));
    p = newline ? newline + 1 : end;
  }
  return p;
}

}  // namespace

const char* DinParser::run(const char* p, const char* end, bool final, std::vector<Access>& out,
                           size_t limit) {
  const auto fast = [](const char*& q, const char* e, std::vector<Access>& o) { return fast_line(q, e, o); };
  return run_lines(p, end, final, out, limit, line_no, fast, [&](std::string_view line) {
    if (Access a; parse_line(line, name, line_no, a)) out.push_back(a);
  });
}

const char* LackeyParser::run(const char* p, const char* end, bool final, std::vector<Access>& out,
                              size_t limit) {
  const auto fast = [](const char*& q, const char* e, std::vector<Access>& o) {
    return fast_lackey_line(q, e, o);
  };
  return run_lines(p, end, final, out, limit, line_no, fast, [&](std::string_view line) {
    Access a;
    bool modify = false;
    if (parse_lackey_line(line, name, line_no, a, modify)) {
      out.push_back(a);
      if (modify) out.push_back({a.address, a.size, AccessKind::write});
    } else {
      ++skipped;
    }
  });
}

const char* BinParser::run(const char* p, const char* end, bool final, uint64_t offset,
                           std::vector<Access>& out, size_t limit) {
  // A record is at most a tag and two 10-byte numbers: with that much left none can run past `end`.
  constexpr ptrdiff_t kMaxRecord = 21;
  const char* const base = p;
  auto at = [&](const char* x) { return offset + uint64_t(x - base); };
  auto fail = [&](const char* x, const std::string& why) {
    return TraceError(name + ": byte " + std::to_string(at(x)) + ": " + why);
  };
  while (p < end && (final || end - p >= kMaxRecord) && out.size() < limit) {
    const char* const record = p;
    auto varint = [&] {
      uint64_t v = 0;
      for (int shift = 0;; shift += 7) {
        if (p >= end) throw fail(record, "record truncated");
        const uint8_t b = uint8_t(*p++);
        if (shift == 63 && (b & 0x7e) != 0) throw fail(p - 1, "number overflows 64 bits");
        v |= uint64_t(b & 0x7f) << shift;
        if (!(b & 0x80)) return v;
        if (shift >= 63) throw fail(p - 1, "number longer than 10 bytes");
      }
    };
    const uint8_t tag = uint8_t(*p++);
    if ((tag & 0xf8) != 0 || (tag & 3) == 3) throw fail(record, "bad record tag " + std::to_string(tag));
    const uint64_t zz = varint();
    address += (zz >> 1) ^ (~(zz & 1) + 1);
    if (tag & 4) {
      const uint64_t s = varint();
      if (s == 0 || s > kMaxAccessBytes) throw fail(record, "size " + std::to_string(s) + " not in 1..4096");
      size = uint32_t(s);
    }
    if (address + (size - 1) < address) throw fail(record, "access runs past the top of the address space");
    out.push_back({address, size, AccessKind(tag & 3)});
  }
  return p;
}

}  // namespace detail

std::vector<Access> parse_din(std::string_view text, const std::string& name) {
  std::vector<Access> out;
  detail::DinParser parser{name};
  parser.run(text.data(), text.data() + text.size(), true, out);
  return out;
}

std::vector<Access> parse_lackey(std::string_view text, const std::string& name) {
  std::vector<Access> out;
  detail::LackeyParser parser{name};
  parser.run(text.data(), text.data() + text.size(), true, out);
  return out;
}

const char* format_name(TraceFormat f) noexcept {
  switch (f) {
    case TraceFormat::din:
      return "din";
    case TraceFormat::bin:
      return "bin";
    case TraceFormat::lackey:
      return "lackey";
  }
  return "?";
}

std::vector<Access> parse_bin(std::string_view bytes, const std::string& name) {
  if (bytes.size() < kBinMagic.size() || bytes.substr(0, kBinMagic.size()) != kBinMagic)
    throw TraceError(name + ": not a raycurve binary trace (the file must start with \"RCTRACE\\x01\")");
  std::vector<Access> out;
  out.reserve((bytes.size() - kBinMagic.size()) / 2);  // at least two bytes per record
  detail::BinParser parser{name};
  parser.run(bytes.data() + kBinMagic.size(), bytes.data() + bytes.size(), true, kBinMagic.size(), out);
  return out;
}

void TraceReader::Close::operator()(gzFile_s* f) const {
  gzclose(f);
}

TraceReader::TraceReader(const std::string& path, TraceFormat format, bool detect)
    : path_(path == "-" ? "standard input" : path), format_(format), buffer_(kBlock) {
  din_.name = bin_.name = lackey_.name = path_;
  errno = 0;
  if (path == "-") {
    const int fd = dup(STDIN_FILENO);
    file_name_ = "<fd:" + std::to_string(fd) + ">";
    if (fd >= 0) {
      file_.reset(gzdopen(fd, "rb"));
      if (!file_) close(fd);
    }
  } else {
    file_name_ = path;
    file_.reset(gzopen(path.c_str(), "rb"));
  }
  if (!file_) throw TraceError(path_ + ": cannot open: " + (errno ? std::strerror(errno) : "out of memory"));
  gzbuffer(file_.get(), 1 << 17);
  fill();
  const std::string_view head(buffer_.data(), std::min(end_, kBinMagic.size()));
  if (detect) {
    const std::string_view text(buffer_.data(), end_);
    const std::string_view first = text.substr(0, text.find('\n'));
    format_ = head == kBinMagic                            ? TraceFormat::bin
              : valgrind_line(first) || lackey_form(first) ? TraceFormat::lackey
                                                           : TraceFormat::din;
  }
  if (format_ == TraceFormat::bin) {
    if (head != kBinMagic)
      throw TraceError(path_ + ": not a raycurve binary trace (the file must start with \"RCTRACE\\x01\")");
    begin_ = kBinMagic.size();
  }
}

TraceReader::~TraceReader() = default;

uint64_t TraceReader::file_offset() const {
  const auto at = gzoffset(file_.get());
  return at < 0 ? bytes_read() : uint64_t(at);
}

void TraceReader::fill() {
  if (begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    offset_ += begin_;
    end_ -= begin_;
    begin_ = 0;
  }
  // zlib's messages start with the name it was opened with ("<fd:N>" for standard input).
  auto failure = [&](int code, const char* why) {
    std::string message = code == Z_ERRNO ? std::strerror(errno) : why;
    const std::string own = file_name_ + ": ";
    if (message.rfind(own, 0) == 0) message.erase(0, own.size());
    return TraceError(path_ + ": read error: " + message);
  };
  while (end_ < buffer_.size() && !eof_) {
    const int got = gzread(file_.get(), buffer_.data() + end_, unsigned(buffer_.size() - end_));
    int code = Z_OK;
    const char* why = gzerror(file_.get(), &code);
    // At the end zlib may only now report damage (a truncated or corrupt stream).
    if (got < 0 || (got == 0 && code != Z_OK)) throw failure(code, why);
    if (got == 0) eof_ = true;
    end_ += size_t(got);
  }
}

const std::vector<Access>& TraceReader::next() {
  out_.clear();
  for (;;) {
    const char* const b = buffer_.data();
    const char* const stop = format_ == TraceFormat::din
                                 ? din_.run(b + begin_, b + end_, eof_, out_, kMaxAccesses)
                             : format_ == TraceFormat::lackey
                                 ? lackey_.run(b + begin_, b + end_, eof_, out_, kMaxAccesses)
                                 : bin_.run(b + begin_, b + end_, eof_, offset_ + begin_, out_, kMaxAccesses);
    begin_ = size_t(stop - b);
    if (!out_.empty() || (eof_ && begin_ == end_)) return out_;
    // Nothing whole in what is left: read on.
    if (begin_ == 0 && end_ == buffer_.size())
      throw TraceError(path_ + ":" +
                       std::to_string((format_ == TraceFormat::lackey ? lackey_.line_no : din_.line_no) + 1) +
                       ": line longer than " + std::to_string(kBlock) + " bytes");
    fill();
  }
}

ReadAhead::ReadAhead(const std::string& path, TraceFormat format, bool detect, Threading threading,
                     Arrange arrange)
    : reader_(path, format, detect), format_(reader_.format()), arrange_(std::move(arrange)) {
  if (threading == Threading::always || (threading == Threading::automatic && usable_cpus() > 1))
    thread_ = std::thread([this] { run(); });
}

ReadAhead::~ReadAhead() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

bool ReadAhead::read_into(Slot& s) {
  const auto t0 = std::chrono::steady_clock::now();
  bool last = false;
  try {
    reader_.next_into(s.accesses);
    s.file_offset = reader_.file_offset();
    s.skipped = reader_.skipped_lines();
    last = s.accesses.empty();
    if (!last && arrange_) arrange_(s.accesses, s.info);
  } catch (...) {
    s.error = std::current_exception();
    last = true;
  }
  busy_ns_.fetch_add(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count(),
      std::memory_order_relaxed);
  return last;
}

void ReadAhead::run() {
  for (size_t put = 0;; put = (put + 1) % kSlots) {
    Slot& s = slots_[put];
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || !s.full; });
      if (stop_) return;
    }
    const bool last = read_into(s);  // the slot is not full, so the caller leaves it alone
    {
      std::lock_guard<std::mutex> lock(mutex_);
      s.full = true;
    }
    changed_.notify_all();
    if (last) return;
  }
}

const std::vector<Access>& ReadAhead::next() {
  static const std::vector<Access> none;
  if (!thread_.joinable()) {  // one slot, read here
    Slot& s = slots_[0];
    if (s.error) std::rethrow_exception(s.error);
    if (finished_) return none;
    finished_ = read_into(s);
    if (s.error) std::rethrow_exception(s.error);
    given_skipped_ = s.skipped;
    given_info_ = &s.info;
    if (!finished_) given_offset_ = s.file_offset;
    return s.accesses;
  }
  if (holding_) {  // the block given last is done with: its slot may be read into again
    {
      std::lock_guard<std::mutex> lock(mutex_);
      slots_[(take_ + kSlots - 1) % kSlots].full = false;
    }
    changed_.notify_all();
    holding_ = false;
  }
  Slot& s = slots_[take_];
  if (finished_) {  // past the end, or the error: the reading thread has stopped, on this slot
    if (s.error) std::rethrow_exception(s.error);
    return none;
  }
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return s.full; });
  }
  given_skipped_ = s.skipped;
  given_info_ = &s.info;
  if (s.error || s.accesses.empty()) {
    finished_ = true;
    if (s.error) std::rethrow_exception(s.error);
    return none;
  }
  given_offset_ = s.file_offset;
  holding_ = true;
  take_ = (take_ + 1) % kSlots;
  return s.accesses;
}

std::vector<Access> read_trace(const std::string& path, TraceFormat format, bool detect) {
  TraceReader reader(path, format, detect);
  std::vector<Access> out;
  for (;;) {
    const std::vector<Access>& block = reader.next();
    if (block.empty()) return out;
    out.insert(out.end(), block.begin(), block.end());
  }
}

size_t after_data_accesses(std::span<const Access> trace, uint64_t n) {
  size_t i = 0;
  for (; i < trace.size() && n > 0; ++i)
    if (trace[i].kind == AccessKind::read || trace[i].kind == AccessKind::write) --n;
  return i;
}

uint64_t replay(AccessSink& sink, std::span<const Access> trace, uint64_t* control) {
  return sink.records(trace.data(), trace.size(), control);
}

uint64_t AccessSink::records(const Access* records, size_t count, uint64_t* control) {
  AccessSink& sink = *this;
  constexpr size_t kBatch = 256;
  uint64_t batch[kBatch];
  size_t n = 0;
  uint32_t size = 0;
  uint64_t data = 0;
  auto flush = [&] {
    if (n) sink.reads(batch, n, size);
    n = 0;
  };
  const Access* p = records;
  const Access* const end = p + count;
  while (p != end) {
    // Four reads of the batch's size that fit it, tested together with one branch: most of a ray trace.
    if (end - p >= 4 && n + 4 <= kBatch) {
      const bool same = (p[0].kind == AccessKind::read) & (p[1].kind == AccessKind::read) &
                        (p[2].kind == AccessKind::read) & (p[3].kind == AccessKind::read) &
                        (p[0].size == size) & (p[1].size == size) & (p[2].size == size) & (p[3].size == size);
      if (same) {
        for (size_t k = 0; k < 4; ++k) batch[n + k] = p[k].address;
        n += 4;
        data += 4;
        p += 4;
        continue;
      }
    }
    const Access& a = *p++;
    if (a.kind == AccessKind::instruction) continue;
    if (a.kind == AccessKind::copy_back || a.kind == AccessKind::invalidate) [[unlikely]] {
      flush();
      if (a.kind == AccessKind::copy_back)
        sink.copy_back(a.address, a.size == 0);
      else
        sink.invalidate(a.address, a.size == 0);
      if (control) ++*control;
      continue;
    }
    ++data;
    if (a.kind == AccessKind::write) {
      flush();
      sink.access(a.address, a.size, true);
      continue;
    }
    if (a.size != size || n == kBatch) {
      flush();
      size = a.size;
    }
    batch[n++] = a.address;
  }
  flush();
  return data;
}

void detail::BufferedWriter::flush() {
  out_.write(buf_.data(), std::streamsize(buf_.size()));
  buf_.clear();
}

void DinWriter::line(char kind, uint64_t address, uint32_t size) {
  // "K ADDRESS SIZE\n": at most 2 + 16 + 1 + 8 + 1 characters, written in place with to_chars.
  const size_t at = buf_.size();
  buf_.resize(at + 28);
  char* const begin = buf_.data() + at;
  char* p = begin;
  *p++ = kind;
  *p++ = ' ';
  p = std::to_chars(p, begin + 28, address, 16).ptr;
  *p++ = ' ';
  p = std::to_chars(p, begin + 28, size, 16).ptr;
  *p++ = '\n';
  buf_.resize(at + size_t(p - begin));
  flush_when_full();
}

BinWriter::BinWriter(std::ostream& out) : BufferedWriter(out) {
  buf_.append(kBinMagic);
}

void BinWriter::put(uint64_t address, uint32_t size, AccessKind kind) {
  if (uint8_t(kind) > uint8_t(AccessKind::instruction))
    throw SpecError("raycurve's binary trace holds reads, writes and instruction fetches only");
  auto varint = [this](uint64_t v) {
    while (v >= 0x80) {
      buf_.push_back(char(uint8_t(v) | 0x80));
      v >>= 7;
    }
    buf_.push_back(char(v));
  };
  const bool with_size = size != prev_size_;
  buf_.push_back(char(uint8_t(kind) | (with_size ? 4 : 0)));
  const uint64_t delta = address - prev_address_;
  varint((delta << 1) ^ (0 - (delta >> 63)));
  if (with_size) varint(size);
  prev_address_ = address;
  prev_size_ = size;
  flush_when_full();
}

}  // namespace raycurve::sim
