// Text helpers that the simulator's parsers, the renderer's library and the command line share: lists
// split at a separator, bytes made safe to show in a one-line message, and the "I/N" of a shard.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace raycurve {

// The pieces of `s` between separators, empty pieces included: "a,,b" -> {"a", "", "b"}; "" -> {""}.
std::vector<std::string> split(std::string_view s, char sep);

// `s` as a message may quote it: bytes outside printable ASCII written \xNN, and cut after `most` bytes
// with "..." (a field of a damaged file may be a megabyte of anything).
std::string shown(std::string_view s, size_t most = 40);

// `s` as one line of a terminal: line breaks and tabs become spaces, other control bytes \xNN, so that
// no message (a library's, or one quoting a damaged file) can break the line or drive the terminal;
// bytes from 0x80 up pass, being UTF-8 in file names. Trailing spaces are dropped.
std::string one_line(std::string_view s);

// "I/N": shard I of N, each a plain decimal number (digits only, nothing before or after), N >= 1 and
// I < N. None for anything else ("1/", "1/2x", "-1/2", "2/2", " 1/2").
struct ShardIndex {
  uint64_t index = 0, count = 1;
};
std::optional<ShardIndex> parse_shard(std::string_view s);

}  // namespace raycurve
