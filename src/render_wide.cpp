// render_wide.hpp's entry points: the native render of render_paths.hpp, compiled for x86-64-v4.
#include "render_wide.hpp"

#include "render_paths.hpp"

namespace raycurve::detail {

template <class V, class L>
RenderResult render_native_wide(const Volume<V, L>& volume, const RenderOptions& options,
                                const TransferFunction& tf) {
  return render_impl(volume, options, tf, PlainLoads{}, options.threads);
}

#define RAYCURVE_WIDE_INSTANCES(L)                                                           \
  template RenderResult render_native_wide(const Volume<uint8_t, L>&, const RenderOptions&,  \
                                           const TransferFunction&);                         \
  template RenderResult render_native_wide(const Volume<uint16_t, L>&, const RenderOptions&, \
                                           const TransferFunction&);                         \
  template RenderResult render_native_wide(const Volume<float, L>&, const RenderOptions&,    \
                                           const TransferFunction&);                         \
  template RenderResult render_native_wide(const Volume<Rgba32f, L>&, const RenderOptions&,  \
                                           const TransferFunction&);
RAYCURVE_WIDE_INSTANCES(ScanlineLayout)
RAYCURVE_WIDE_INSTANCES(MortonLayout)
RAYCURVE_WIDE_INSTANCES(HilbertLayout)
RAYCURVE_WIDE_INSTANCES(BrickedLayout)
#undef RAYCURVE_WIDE_INSTANCES

}  // namespace raycurve::detail
