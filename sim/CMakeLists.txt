# raycurve::sim: the cache simulator, usable on any address trace. It depends on nothing of the renderer
# (zlib reads compressed traces).
add_library(raycurve_sim
  src/spec.cpp
  src/cache.cpp
  src/cpu.cpp
  src/hierarchy_avx512.cpp
  src/hierarchy.cpp
  src/trace.cpp
  src/sweep.cpp
  src/partition.cpp
)
add_library(raycurve::sim ALIAS raycurve_sim)
target_include_directories(raycurve_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(raycurve_sim PUBLIC raycurve_flags PRIVATE ZLIB::ZLIB Threads::Threads)
# The access paths compiled once more for AVX-512F, run where the CPU has it (hierarchy_kernels.hpp).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set_source_files_properties(src/hierarchy_avx512.cpp PROPERTIES COMPILE_OPTIONS -mavx512f)
endif()
