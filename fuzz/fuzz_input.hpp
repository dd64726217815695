// What the fuzz targets share: the input as a file (the volume loaders read files through teem and
// niftilib), and the rule every target checks: bad input may only ever raise the documented errors.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace raycurve::fuzz {

// Writes the input to a per-process file named with `suffix` (the loaders pick formats by extension)
// and returns its path. Memory-backed where /dev/shm exists.
inline std::string as_file(const uint8_t* data, size_t size, const std::string& suffix) {
  static const std::string dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  const std::string path = dir + "/raycurve-fuzz-" + std::to_string(getpid()) + suffix;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
  return path;
}

}  // namespace raycurve::fuzz
