# raycurve::sim: the cache simulator, usable on any address trace. It depends on nothing of the renderer:
# raycurve::base alone of this project, and zlib, which reads compressed traces.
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
target_include_directories(raycurve_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(raycurve_sim PUBLIC cxx_std_20)
set_target_properties(raycurve_sim PROPERTIES EXPORT_NAME sim)
target_link_libraries(raycurve_sim PUBLIC raycurve::base PRIVATE $<BUILD_INTERFACE:raycurve_flags> ZLIB::ZLIB Threads::Threads)
# The access paths compiled once more for AVX-512F, run where the CPU has it (hierarchy_kernels.hpp).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set_source_files_properties(src/hierarchy_avx512.cpp PROPERTIES COMPILE_OPTIONS -mavx512f)
endif()
