// Fuzzes the transfer-function JSON parser: bad JSON or bad control points raise InputError; a function
// that parses maps every density to a colour in [0, 1].
#include <cmath>
#include <cstdint>
#include <string>

#include "raycurve/error.hpp"
#include "raycurve/transfer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const raycurve::TransferFunction tf = raycurve::TransferFunction::from_json(text, "fuzz.json");
    for (float d : {-1.0f, 0.0f, 0.25f, 0.5f, 1.0f, 2.0f, NAN}) {
      const auto c = tf(d);
      for (float v : {c.r, c.g, c.b, c.a})
        if (!(v >= 0.0f && v <= 1.0f)) __builtin_trap();
    }
  } catch (const raycurve::InputError&) {
  }
  return 0;
}
