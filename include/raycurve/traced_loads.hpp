// The tracing load policy (loads.hpp): each load made, and recorded in a sim::LoadBatch.
#pragma once

#include <cstdint>

#include "raycurve/loads.hpp"
#include "raycurve/sim/hierarchy.hpp"

namespace raycurve {

struct TracedLoads {
  sim::LoadBatch* batch;
  template <class T>
  const T& data(const T* base, uint64_t index) const {
    batch->data(reinterpret_cast<uint64_t>(base + index));
    return base[index];
  }
  template <class T>
  T lookup(const T* p) const {
    static_assert(sizeof(T) <= 64, "a lookup reads one small entry");
    batch->lookup(reinterpret_cast<uint64_t>(p), uint32_t(sizeof(T)));
    return *p;
  }
};

}  // namespace raycurve
