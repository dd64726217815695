#include "raycurve/curve.hpp"

namespace raycurve {

bool cpu_has_bmi2() noexcept {
#if defined(RAYCURVE_X86)
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("bmi2") != 0;
  }();
  return has;
#else
  return false;
#endif
}

namespace detail {
const bool g_use_bmi2 = cpu_has_bmi2();
}  // namespace detail

const char* curve_name(Curve c) noexcept {
  switch (c) {
    case Curve::scanline:
      return "scanline";
    case Curve::morton:
      return "morton";
    case Curve::hilbert:
      return "hilbert";
  }
  return "?";
}

}  // namespace raycurve
