// Address traces: reading them from files, writing them from a running program.
//
// Text (din), one access per line, as DineroIV reads it; blank lines and lines starting with '#' are
// ignored, as is anything after a '#':
//   extended din, DineroIV's default:  KIND HEXADDR HEXSIZE [anything]   e.g. "r 7ffd1234 4"
//     KIND r read, w write, i instruction fetch, m miscellaneous (a read), c copy-back, v invalidate,
//     in either case. A copy-back writes back the line holding the address where it is dirty, in every
//     level, and keeps it; an invalidate drops that line from every level without a write-back; with
//     size 0 either applies to every line.
//   traditional din (Dinero III):      LABEL HEXADDR [anything]
//     LABEL 0 read, 1 write, 2 instruction fetch, 3 miscellaneous, 4 copy-back, 5 invalidate (DineroIV's
//     access types); the access is the 4-byte word holding the address, as DineroIV has it.
// Both dialects may be mixed; hex may carry a 0x prefix; fields are separated by spaces or tabs. Addresses
// are at most 64 bits, sizes 1..1000 (hex: 4096 bytes, a page; no single access spans more, and the bound
// keeps the simulator's memory proportional to the trace), and an access may not run past the top of the
// address space.
//
// valgrind lackey (--trace-mem=yes), one access per line:
//   "I  HEXADDR,SIZE" instruction fetch, " L HEXADDR,SIZE" load, " S HEXADDR,SIZE" store,
//   " M HEXADDR,SIZE" modify (a load, then a store: two accesses); SIZE decimal, 1..4096.
// valgrind's own lines ("==PID== ...", "--PID-- ...", "**PID** ...") and blank lines are skipped and counted.
//
// Binary (bin), raycurve's compact format: the 8 bytes "RCTRACE\x01", then one record per access:
//   one tag byte: bits 0-1 kind (0 read, 1 write, 2 instruction fetch), bit 2 set when a size follows,
//                 bits 3-7 zero;
//   the address as the difference to the previous record's address (the first: to 0), zigzag-encoded
//   (0, -1, 1, -2, ... -> 0, 1, 2, 3, ...) in LEB128 (7 bits per byte, low first, high bit = more);
//   when bit 2 is set, the size in LEB128 (1..4096); otherwise the previous record's size (first: 1).
// A ray's accesses are near each other, so a record is typically 2-3 bytes (16 as plain fields).
//
// Malformed content throws TraceError naming the file and line (text) or byte offset (bin), and what was
// expected. A text line may be at most 1 MiB long (TraceReader reads blocks of that size); parse_din and
// parse_lackey have no such bound.
//
// TraceReader streams a file a block at a time, so a trace of any length is simulated in bounded memory
// (what raycurve simulate does); read_trace loads a whole file. Both read gzip-compressed files as they
// are (through zlib, whatever the name), and "-" is standard input; a binary trace's byte offsets then
// count the decompressed bytes. Detection picks bin by its magic, lackey by a first line of valgrind's or
// of lackey's form, and din otherwise.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "raycurve/sim/hierarchy.hpp"

struct gzFile_s;  // zlib's

namespace raycurve::sim {

enum class TraceFormat { din, bin, lackey };
const char* format_name(TraceFormat f) noexcept;

inline constexpr std::string_view kBinMagic{"RCTRACE\x01", 8};
inline constexpr uint64_t kMaxAccessBytes = 4096;  // the largest access a trace may hold

std::vector<Access> parse_din(std::string_view text, const std::string& name);
std::vector<Access> parse_bin(std::string_view bytes, const std::string& name);
std::vector<Access> parse_lackey(std::string_view text, const std::string& name);

// Reads a file; the format is given, or detected from the magic when `detect` is true.
std::vector<Access> read_trace(const std::string& path, TraceFormat format, bool detect = false);

namespace detail {
// Incremental parsers: each appends to `out` the accesses of what it can consume of [p, end), up to
// `out` holding `limit`, and returns where it stopped (the start of a line or record that runs past
// `end`, unless `final`, when all of it is consumed or refused; or the first one past the limit).
struct DinParser {
  std::string name;
  size_t line_no = 0;  // lines consumed so far
  const char* run(const char* p, const char* end, bool final, std::vector<Access>& out,
                  size_t limit = SIZE_MAX);
};
struct LackeyParser {
  std::string name;
  size_t line_no = 0;    // lines consumed so far
  uint64_t skipped = 0;  // valgrind's own lines and blank ones
  const char* run(const char* p, const char* end, bool final, std::vector<Access>& out,
                  size_t limit = SIZE_MAX);
};
struct BinParser {
  std::string name;
  uint64_t address = 0;
  uint32_t size = 1;
  // `offset` is the file offset of p, for the messages.
  const char* run(const char* p, const char* end, bool final, uint64_t offset, std::vector<Access>& out,
                  size_t limit = SIZE_MAX);
};
}  // namespace detail

// A trace file read in blocks of 1 MiB: next() gives the following accesses, at most kMaxAccesses at a
// time.
class TraceReader {
 public:
  // Opens the file, or standard input for "-" (TraceError when it cannot); the format is given, or
  // detected from the first bytes.
  TraceReader(const std::string& path, TraceFormat format, bool detect = false);
  ~TraceReader();
  TraceReader(const TraceReader&) = delete;
  TraceReader& operator=(const TraceReader&) = delete;

  // 512 KiB of Access records: each block the caller passes over (counting, replaying into each of
  // several simulators) stays in the host's L2 where one from all of a 1 MiB block (about 400 K accesses
  // of a ray trace, 6 MiB) did not.
  static constexpr size_t kMaxAccesses = size_t{1} << 15;
  TraceFormat format() const { return format_; }
  // The next accesses in file order, empty once the file is read. Throws TraceError for malformed
  // content (file and line, or byte offset) and read errors.
  const std::vector<Access>& next();
  // The same, moved into `out` (whose storage then serves this reader's next blocks): for a caller that
  // keeps the block while the reader goes on.
  void next_into(std::vector<Access>& out) {
    next();
    out.swap(out_);
  }
  // Lines skipped so far: valgrind's own and blank ones in a lackey trace.
  uint64_t skipped_lines() const { return lackey_.skipped; }
  // Bytes of the trace read so far (decompressed).
  uint64_t bytes_read() const { return offset_ + end_; }
  // How far into the file itself (compressed, where it is) the reading has gone, for progress.
  uint64_t file_offset() const;

 private:
  static constexpr size_t kBlock = size_t{1} << 20;
  struct Close {
    void operator()(gzFile_s* f) const;
  };
  void fill();             // moves the unparsed bytes to the front and reads on
  std::string path_;       // for messages: the path, or "standard input"
  std::string file_name_;  // what zlib calls it
  std::unique_ptr<gzFile_s, Close> file_;
  TraceFormat format_;
  std::vector<char> buffer_;
  size_t begin_ = 0, end_ = 0;  // unparsed bytes
  uint64_t offset_ = 0;         // file offset of buffer_[0]
  bool eof_ = false;
  detail::DinParser din_;
  detail::BinParser bin_;
  detail::LackeyParser lackey_;
  std::vector<Access> out_;
};

// A TraceReader on a thread of its own, reading and parsing up to kSlots blocks ahead of its caller, so
// that reading a trace overlaps simulating it: on the real render's binary trace the two took 0.20 s
// and 0.25 s one after the other. next() gives the same blocks in the same order; an error in the file
// (TraceError) is thrown by the next() that reaches its place, after every block before it, and again
// by any later call. The file is opened in the constructor, in the caller's thread, with its errors.
// Where the process may run on one CPU only (taskset, a container of one core), where the two threads
// would take turns and run 5-10% slower than one, it reads in the caller's thread as TraceReader does.
class ReadAhead {
 public:
  enum class Threading { automatic, always, never };
  // Work done on each block where it is read, after parsing, for the caller: a partitioned simulator
  // regroups the block by partition there (PartitionedHierarchy::arrange), off the simulating threads.
  // It may reorder the block and leaves what it found in `info`.
  using Arrange = std::function<void(std::vector<Access>& block, std::vector<uint64_t>& info)>;
  ReadAhead(const std::string& path, TraceFormat format, bool detect = false,
            Threading threading = Threading::automatic, Arrange arrange = {});
  ~ReadAhead();  // stops the reading thread and waits for it
  ReadAhead(const ReadAhead&) = delete;
  ReadAhead& operator=(const ReadAhead&) = delete;

  TraceFormat format() const { return format_; }
  // As TraceReader::next(); the block stays valid until the next call.
  const std::vector<Access>& next();
  // How far into the file (compressed, where it is) the block last given reaches: for progress.
  uint64_t file_offset() const { return given_offset_; }
  // TraceReader::skipped_lines() as of the block last given.
  uint64_t skipped_lines() const { return given_skipped_; }
  // What the Arrange left for the block last given.
  const std::vector<uint64_t>& info() const { return *given_info_; }
  // The time spent reading and parsing so far (on the reading thread: its waits for the caller left out).
  double busy_seconds() const { return double(busy_ns_.load(std::memory_order_relaxed)) * 1e-9; }
  // Whether a thread of its own reads.
  bool threaded() const { return thread_.joinable(); }

  static constexpr size_t kSlots = 3;

 private:
  struct Slot {
    std::vector<Access> accesses;
    uint64_t file_offset = 0, skipped = 0;
    std::vector<uint64_t> info;
    std::exception_ptr error;
    bool full = false;  // written by the reading thread, not yet given back by the caller
  };
  void run();
  // One block into `s`, timed; true at the end of the trace or at an error (then in s.error).
  bool read_into(Slot& s);
  TraceReader reader_;
  TraceFormat format_;
  Slot slots_[kSlots];
  size_t take_ = 0;        // the caller's next slot
  bool holding_ = false;   // the caller holds the slot before take_
  bool finished_ = false;  // the caller has had the end (or the error)
  uint64_t given_offset_ = 0, given_skipped_ = 0;
  const std::vector<uint64_t>* given_info_ = &slots_[0].info;
  Arrange arrange_;
  std::atomic<int64_t> busy_ns_{0};
  std::mutex mutex_;
  std::condition_variable changed_;
  bool stop_ = false;
  std::thread thread_;
};

// Sends the records of a trace to a sink in order (AccessSink::records): instruction fetches skipped,
// copy-backs and invalidates to the sink's copy_back() and invalidate() (and added to *control where
// given). Returns how many data accesses it sent.
uint64_t replay(AccessSink& sink, std::span<const Access> trace, uint64_t* control = nullptr);
// Where the data accesses of `trace` reach `n`: the index just past its n-th data access (reads and
// writes; instruction fetches and copy-backs and invalidates are not counted), or trace.size() where it
// holds fewer. For splitting a block at a warm-up's end or a limit.
size_t after_data_accesses(std::span<const Access> trace, uint64_t n);

namespace detail {
// What both writers share: up to 64 KiB held, written to the stream as it fills and when destroyed.
class BufferedWriter : public AccessSink {
 public:
  ~BufferedWriter() override { flush(); }

 protected:
  explicit BufferedWriter(std::ostream& out) : out_(out) {}
  void flush();
  void flush_when_full() {
    if (buf_.size() > (1 << 16)) flush();
  }
  std::string buf_;

 private:
  std::ostream& out_;
};
}  // namespace detail

// Streams data accesses (and instruction fetches, with instruction()) to another tool, as extended din.
class DinWriter final : public detail::BufferedWriter {
 public:
  explicit DinWriter(std::ostream& out) : BufferedWriter(out) {}
  void access(uint64_t address, uint32_t size, bool write) override {
    line(write ? 'w' : 'r', address, size);
  }
  void instruction(uint64_t address, uint32_t size) { line('i', address, size); }
  void copy_back(uint64_t address, bool all) override { line('c', address, all ? 0 : 1); }
  void invalidate(uint64_t address, bool all) override { line('v', address, all ? 0 : 1); }

 private:
  void line(char kind, uint64_t address, uint32_t size);
};

class BinWriter final : public detail::BufferedWriter {
 public:
  explicit BinWriter(std::ostream& out);
  void access(uint64_t address, uint32_t size, bool write) override {
    put(address, size, write ? AccessKind::write : AccessKind::read);
  }
  void put(uint64_t address, uint32_t size, AccessKind kind);

 private:
  uint64_t prev_address_ = 0;
  uint32_t prev_size_ = 1;
};

}  // namespace raycurve::sim
