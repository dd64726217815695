find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's main, compiled once.
add_library(raycurve_test_main OBJECT test_main.cpp)
target_link_libraries(raycurve_test_main PUBLIC Catch2::Catch2)

# One test program per header; each TEST_CASE becomes a ctest test.
function(raycurve_test name)
  add_executable(${name} ${name}.cpp $<TARGET_OBJECTS:raycurve_test_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 ${ARGN})
  target_compile_definitions(${name} PRIVATE RAYCURVE_BINARY="$<TARGET_FILE:raycurve>"
                                             RAYCURVE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  catch_discover_tests(${name} PROPERTIES TIMEOUT 600)
endfunction()

raycurve_test(curve_test raycurve::core)
raycurve_test(layout_test raycurve::core)
raycurve_test(coherence_test raycurve::core)
raycurve_test(report_test raycurve::core)
raycurve_test(topology_test raycurve::core)
raycurve_test(counters_test raycurve::core)
raycurve_test(random_test raycurve::core)
raycurve_test(spec_test raycurve::sim)
raycurve_test(cache_test raycurve::sim)
raycurve_test(hierarchy_test raycurve::sim raycurve::core)
raycurve_test(trace_test raycurve::sim raycurve::core)
raycurve_test(sweep_test raycurve::sim raycurve::core)
raycurve_test(cli_test raycurve::core)
add_dependencies(cli_test raycurve)
