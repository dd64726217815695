// Fuzzes every volume loader: the first input byte picks the format (den, raw, nrrd, nhdr + data, nii,
// nii.gz), the rest is the file. Bad files must raise InputError; nothing else may escape, crash, leak or
// allocate beyond what the file justifies (libFuzzer's -rss_limit_mb and -malloc_limit_mb catch that).
#include <cstdint>
#include <cstdio>
#include <string>

#include "fuzz_input.hpp"
#include "raycurve/error.hpp"
#include "raycurve/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0] % 6;
  ++data, --size;
  try {
    switch (kind) {
      case 0:
        raycurve::load_den(raycurve::fuzz::as_file(data, size, ".den"));
        break;
      case 1: {
        // Dims and type from two bytes, then the voxels.
        if (size < 2) return 0;
        const raycurve::RawSpec spec{
            {uint32_t(1 + data[0] % 16), uint32_t(1 + data[1] % 16), uint32_t(1 + (data[0] >> 4))},
            raycurve::RawType(data[1] % 3)};
        raycurve::load_raw(raycurve::fuzz::as_file(data + 2, size - 2, ".raw"), spec);
        break;
      }
      case 2:
        raycurve::load_volume(raycurve::fuzz::as_file(data, size, ".nrrd"));
        break;
      case 3: {
        // A detached header: the input up to the first NUL is the header, the rest its data file.
        size_t split = 0;
        while (split < size && data[split] != 0) ++split;
        const std::string data_file = raycurve::fuzz::as_file(data + split, size - split, ".raw");
        std::string header(reinterpret_cast<const char*>(data), split);
        header += "\ndata file: " + data_file + "\n";
        raycurve::load_volume(
            raycurve::fuzz::as_file(reinterpret_cast<const uint8_t*>(header.data()), header.size(), ".nhdr"));
        break;
      }
      case 4:
        raycurve::load_volume(raycurve::fuzz::as_file(data, size, ".nii"));
        break;
      case 5:
        raycurve::load_volume(raycurve::fuzz::as_file(data, size, ".nii.gz"));
        break;
    }
  } catch (const raycurve::InputError&) {
  }
  return 0;
}
