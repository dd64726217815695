#include "raycurve/sim/trace.hpp"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "raycurve/sim/error.hpp"

namespace raycurve::sim {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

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
    int d;
    if (c >= '0' && c <= '9')
      d = c - '0';
    else if (c >= 'a' && c <= 'f')
      d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      d = c - 'A' + 10;
    else
      return false;
    v = v << 4 | uint64_t(d);
  }
  return true;
}

}  // namespace

std::vector<Access> parse_din(std::string_view text, const std::string& name) {
  std::vector<Access> out;
  size_t line_no = 0;
  size_t pos = 0;
  std::vector<std::string_view> fields;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    fields.clear();
    for (size_t i = 0; i < line.size();) {
      while (i < line.size() && is_space(line[i])) ++i;
      const size_t start = i;
      while (i < line.size() && !is_space(line[i])) ++i;
      if (i > start) fields.push_back(line.substr(start, i - start));
    }
    if (fields.empty()) continue;
    auto fail = [&](const std::string& why) {
      return TraceError(name + ":" + std::to_string(line_no) + ": " + why);
    };
    const std::string_view label = fields[0];
    Access a{0, 1, AccessKind::read};
    size_t expected;
    if (label == "r" || label == "w" || label == "i") {
      a.kind = label == "r" ? AccessKind::read : label == "w" ? AccessKind::write : AccessKind::instruction;
      expected = 3;
    } else if (label == "0" || label == "1" || label == "2") {
      a.kind = AccessKind(label[0] - '0');
      expected = 2;
    } else if (label == "3" || label == "4") {
      throw fail("traditional din label " + std::string(label) + " (" +
                 (label == "3" ? "escape" : "cache flush") +
                 ") is not supported; expected 0 (read), 1 (write) or 2 (instruction fetch)");
    } else {
      throw fail("unknown access type '" + std::string(label) +
                 "' (expected r, w or i followed by HEXADDR HEXSIZE, or 0, 1 or 2 followed by HEXADDR)");
    }
    if (fields.size() != expected)
      throw fail("expected " + std::to_string(expected) + " fields (" +
                 (expected == 3 ? "r|w|i HEXADDR HEXSIZE" : "LABEL HEXADDR") + "), got " +
                 std::to_string(fields.size()));
    bool overflow = false;
    if (!parse_hex(fields[1], a.address, overflow))
      throw fail(overflow ? "address " + std::string(fields[1]) + " overflows 64 bits"
                          : "address '" + std::string(fields[1]) + "' is not hexadecimal");
    if (expected == 3) {
      uint64_t size = 0;
      if (!parse_hex(fields[2], size, overflow))
        throw fail(overflow ? "size " + std::string(fields[2]) + " overflows"
                            : "size '" + std::string(fields[2]) + "' is not hexadecimal");
      if (size == 0) throw fail("size 0: an access covers at least one byte");
      if (size > kMaxAccessBytes)
        throw fail("size " + std::string(fields[2]) + " exceeds 1000 (4096 bytes, the most one access may span)");
      a.size = uint32_t(size);
    }
    if (a.address + (a.size - 1) < a.address)
      throw fail("access at " + std::string(fields[1]) + " runs past the top of the address space");
    out.push_back(a);
  }
  return out;
}

std::vector<Access> parse_bin(std::string_view bytes, const std::string& name) {
  if (bytes.size() < kBinMagic.size() || bytes.substr(0, kBinMagic.size()) != kBinMagic)
    throw TraceError(name + ": not a raycurve binary trace (the file must start with \"RCTRACE\\x01\")");
  std::vector<Access> out;
  size_t pos = kBinMagic.size();
  uint64_t address = 0;
  uint32_t size = 1;
  auto fail = [&](size_t at, const std::string& why) {
    return TraceError(name + ": byte " + std::to_string(at) + ": " + why);
  };
  auto varint = [&](size_t record) {
    uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      if (pos >= bytes.size()) throw fail(record, "record truncated");
      const uint8_t b = uint8_t(bytes[pos++]);
      if (shift == 63 && (b & 0x7e) != 0) throw fail(pos - 1, "number overflows 64 bits");
      v |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
      if (shift >= 63) throw fail(pos - 1, "number longer than 10 bytes");
    }
  };
  // At least two bytes per record: reserve no more than the input can hold.
  out.reserve((bytes.size() - pos) / 2);
  while (pos < bytes.size()) {
    const size_t record = pos;
    const uint8_t tag = uint8_t(bytes[pos++]);
    if ((tag & 0xf8) != 0 || (tag & 3) == 3) throw fail(record, "bad record tag " + std::to_string(tag));
    const uint64_t zz = varint(record);
    const uint64_t delta = (zz >> 1) ^ (~(zz & 1) + 1);
    address += delta;
    if (tag & 4) {
      const uint64_t s = varint(record);
      if (s == 0 || s > kMaxAccessBytes)
        throw fail(record, "size " + std::to_string(s) + " not in 1..4096");
      size = uint32_t(s);
    }
    if (address + (size - 1) < address) throw fail(record, "access runs past the top of the address space");
    out.push_back({address, size, AccessKind(tag & 3)});
  }
  return out;
}

std::vector<Access> read_trace(const std::string& path, TraceFormat format, bool detect) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TraceError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw TraceError(path + ": read error");
  const std::string data = ss.str();
  if (detect)
    format =
        std::string_view(data).substr(0, kBinMagic.size()) == kBinMagic ? TraceFormat::bin : TraceFormat::din;
  return format == TraceFormat::bin ? parse_bin(data, path) : parse_din(data, path);
}

void DinWriter::access(uint64_t address, uint32_t size, bool write) {
  char buf[48];
  const int n = std::snprintf(buf, sizeof buf, "%c %llx %x\n", write ? 'w' : 'r',
                              static_cast<unsigned long long>(address), size);
  out_.write(buf, n);
}

void DinWriter::instruction(uint64_t address, uint32_t size) {
  char buf[48];
  const int n = std::snprintf(buf, sizeof buf, "i %llx %x\n", static_cast<unsigned long long>(address), size);
  out_.write(buf, n);
}

BinWriter::BinWriter(std::ostream& out) : out_(out) {
  buf_.append(kBinMagic);
}

BinWriter::~BinWriter() {
  flush();
}

void BinWriter::flush() {
  out_.write(buf_.data(), std::streamsize(buf_.size()));
  buf_.clear();
}

void BinWriter::put(uint64_t address, uint32_t size, AccessKind kind) {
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
  if (buf_.size() > (1 << 16)) flush();
}

}  // namespace raycurve::sim
