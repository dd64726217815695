find_package(benchmark REQUIRED)

add_executable(raycurve-bench-curves curves_bench.cpp)
target_link_libraries(raycurve-bench-curves PRIVATE raycurve::core benchmark::benchmark)

add_executable(raycurve-bench-layouts layouts_bench.cpp)
target_link_libraries(raycurve-bench-layouts PRIVATE raycurve::core benchmark::benchmark)

# The simulator against the plain reference simulator of the tests.
add_executable(raycurve-bench-sim sim_bench.cpp)
target_include_directories(raycurve-bench-sim PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(raycurve-bench-sim PRIVATE raycurve::sim raycurve::core benchmark::benchmark)

add_executable(raycurve-bench-counters counters_bench.cpp)
target_link_libraries(raycurve-bench-counters PRIVATE raycurve::core benchmark::benchmark)

add_executable(raycurve-bench-render render_bench.cpp)
target_link_libraries(raycurve-bench-render PRIVATE raycurve::core benchmark::benchmark)
