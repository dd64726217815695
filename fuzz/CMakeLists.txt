# libFuzzer targets (the fuzz preset; clang with ASan + UBSan). Seed corpora: tests/fuzz/<target>/.
# Run one: ./build/fuzz/bin/raycurve-fuzz-volume -max_total_time=30 -rss_limit_mb=2048 tests/fuzz/volume
# (scripts/fuzz.sh runs them all for a fixed time, on copies of the corpora).
function(raycurve_fuzz name)
  add_executable(raycurve-fuzz-${name} ${name}_fuzz.cpp)
  target_link_libraries(raycurve-fuzz-${name} PRIVATE raycurve_flags ${ARGN})
  target_link_options(raycurve-fuzz-${name} PRIVATE -fsanitize=fuzzer)
endfunction()

raycurve_fuzz(volume raycurve::core raycurve_volume_formats)
raycurve_fuzz(trace raycurve::sim)
raycurve_fuzz(spec raycurve::sim)
raycurve_fuzz(transfer raycurve::core)
raycurve_fuzz(cli raycurve_cli)
raycurve_fuzz(report raycurve::core)
# The simulator against the plain reference simulator of the tests.
raycurve_fuzz(sim raycurve::sim raycurve_sim_reference)
# Its reference simulator (a header of the tests) compares 64-bit lines everywhere: without comparison
# tracing in this file the target runs more inputs a second, the fast simulator's comparisons still traced.
set_source_files_properties(sim_fuzz.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize-coverage=trace-cmp")
