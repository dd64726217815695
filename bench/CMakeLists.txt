find_package(benchmark REQUIRED)

add_executable(raycurve-bench-curves curves_bench.cpp)
target_link_libraries(raycurve-bench-curves PRIVATE raycurve::core benchmark::benchmark)

add_executable(raycurve-bench-layouts layouts_bench.cpp)
target_link_libraries(raycurve-bench-layouts PRIVATE raycurve::core benchmark::benchmark)
