find_package(benchmark REQUIRED)

# A Google Benchmark program, recorded in the global property RAYCURVE_BENCHMARK_PROGRAMS, from which
# tests/ gives each one its smoke test.
function(raycurve_benchmark name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE raycurve_flags ${ARGN} benchmark::benchmark)
  set_property(GLOBAL APPEND PROPERTY RAYCURVE_BENCHMARK_PROGRAMS ${name})
endfunction()

raycurve_benchmark(raycurve-bench-curves curves_bench.cpp raycurve::core)
raycurve_benchmark(raycurve-bench-layouts layouts_bench.cpp raycurve::core)
# The simulator against the plain reference simulator of the tests.
raycurve_benchmark(raycurve-bench-sim sim_bench.cpp raycurve::sim raycurve::core raycurve_sim_reference)
raycurve_benchmark(raycurve-bench-counters counters_bench.cpp raycurve::core)
raycurve_benchmark(raycurve-bench-render render_bench.cpp raycurve::core)
