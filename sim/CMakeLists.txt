# raycurve::sim: the cache simulator, usable on any address trace. It depends on nothing of the renderer
# (zlib reads compressed traces).
add_library(raycurve_sim
  src/spec.cpp
  src/cache.cpp
  src/hierarchy.cpp
  src/trace.cpp
  src/sweep.cpp
)
add_library(raycurve::sim ALIAS raycurve_sim)
target_include_directories(raycurve_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(raycurve_sim PUBLIC raycurve_flags PRIVATE ZLIB::ZLIB Threads::Threads)
