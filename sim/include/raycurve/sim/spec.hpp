// Cache level specifications: NAME=SIZE:WAYS:LINE[:POLICY], e.g. L1=48K:12:64, L2=1M:8:64:plru,
// LLC=8M:full:64:random. SIZE in bytes with an optional K, M or G suffix (powers of 1024); WAYS a number or
// "full" (one set); LINE a power of two of at least 2 bytes; POLICY lru (the default), plru, fifo or random.
// The set count is SIZE / (WAYS * LINE) and need not be a power of two (a 48K 12-way cache has 64 sets,
// a 1.25M 10-way one 2048; 40K 10-way has 64: the set index is the line address modulo the set count).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace raycurve::sim {

enum class Policy { lru, plru, fifo, random };

const char* policy_name(Policy p) noexcept;
// "lru", "plru", "fifo" or "random"; nothing for any other name.
std::optional<Policy> parse_policy(std::string_view name) noexcept;

struct LevelSpec {
  std::string name;
  uint64_t size = 0;  // bytes
  uint32_t ways = 0;  // resolved: size / line when fully associative
  uint32_t line = 0;  // bytes
  Policy policy = Policy::lru;
  bool fully_associative = false;

  uint64_t sets() const { return size / (uint64_t{ways} * line); }
  bool operator==(const LevelSpec&) const = default;
};

// Throws SpecError saying which part of `text` is wrong and what was expected.
LevelSpec parse_level_spec(std::string_view text);

// "48K", "1M", "4096" -> bytes. Throws SpecError.
uint64_t parse_size(std::string_view text);

// Bytes as SIZE is written: "48K", "1M", "4G", or the plain number where no suffix divides it.
std::string size_text(uint64_t bytes);

// This machine's physical memory in bytes (0 where it cannot be told).
uint64_t physical_memory_bytes() noexcept;
// Throws SpecError when simulating `what` would take `bytes` of state, more than this machine's physical
// memory: such a cache is refused before anything is allocated, rather than left to swapping or the
// kernel's out-of-memory killer. `limit` stands for the machine's memory (0: no limit).
void check_memory(uint64_t bytes, const std::string& what, uint64_t limit = physical_memory_bytes());

// Canonical spec string: parse_level_spec(to_string(s)) == s.
std::string to_string(const LevelSpec& s);

}  // namespace raycurve::sim
