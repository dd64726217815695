// The native render compiled for x86-64-v4 (AVX-512 with VL, BW, DQ and CD), which render_volume() runs
// where the CPU has it: at -march=x86-64-v3 the same code takes up to 1.6x as long on a Zen 4
// (measurements.md). render_wide.cpp is the one file compiled with those flags, and its object keeps
// only these entry points global, its sections out of COMDAT groups (objcopy, src/CMakeLists.txt): no
// inline function or template it compiled can be the copy the linker keeps for other files.
#pragma once

#include "raycurve/render.hpp"

namespace raycurve::detail {

// True where the CPU has x86-64-v4 and RAYCURVE_KERNELS=build is not set; set at static initialisation.
extern const bool g_render_wide;

template <class V, class L>
RenderResult render_native_wide(const Volume<V, L>& volume, const RenderOptions& options,
                                const TransferFunction& tf);

}  // namespace raycurve::detail
