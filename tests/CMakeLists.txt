find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's main, compiled once, at -O1: the framework's runner is no hot path, and on the 2-core VM it
# compiles in 29 s against 45 s at -O3.
add_library(raycurve_test_main OBJECT test_main.cpp)
target_link_libraries(raycurve_test_main PUBLIC Catch2::Catch2)
target_compile_options(raycurve_test_main PRIVATE -O1)

# tests/support: slurp, the scratch directory, running programs (support.hpp).
add_library(raycurve_test_support STATIC support/support.cpp)
target_include_directories(raycurve_test_support PUBLIC support)
target_compile_definitions(raycurve_test_support PRIVATE RAYCURVE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                                           RAYCURVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                           RAYCURVE_BINARY="$<TARGET_FILE:raycurve>")
target_link_libraries(raycurve_test_support PRIVATE raycurve_flags)
# The reports the tests of report reading, compare, its JSON, merge and pool start from (report_fixtures.hpp).
add_library(raycurve_test_reports STATIC support/report_fixtures.cpp)
target_link_libraries(raycurve_test_reports PUBLIC raycurve::core raycurve_test_support PRIVATE raycurve_flags)

# One test program per header; each TEST_CASE becomes a ctest test. A ctest test runs its test case by
# name, and with --warn NoTests a name that matches nothing fails instead of passing with no test run (a
# ';' in a name splits it in two for CMake, so names use none).
#
#   raycurve_test(name library... [SUBSETS subset...])
#
# Each test is labelled with its program and with the subsets the program belongs to. A subset is the
# one place that says which programs a partial build runs: the target raycurve_tests_<subset> builds
# them, and the presets build that target and select the tests by the subset's label.
#   native:  the code with inline BMI2 and AVX-512 paths (the sanitize-native preset)
#   threads: the code that runs threads (the tsan preset)
set(_rc_test_subsets native threads)
foreach(subset ${_rc_test_subsets})
  add_custom_target(raycurve_tests_${subset})
endforeach()
function(raycurve_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SUBSETS")
  foreach(subset ${arg_SUBSETS})
    if(NOT subset IN_LIST _rc_test_subsets)
      message(FATAL_ERROR "raycurve_test(${name}): no test subset ${subset} (${_rc_test_subsets})")
    endif()
    add_dependencies(raycurve_tests_${subset} ${name})
  endforeach()
  add_executable(${name} ${name}.cpp $<TARGET_OBJECTS:raycurve_test_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 raycurve_flags raycurve_test_support ${arg_UNPARSED_ARGUMENTS})
  target_compile_definitions(${name} PRIVATE RAYCURVE_BINARY="$<TARGET_FILE:raycurve>"
                                             RAYCURVE_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  set_property(TARGET ${name} PROPERTY RAYCURVE_TEST_LABELS ${name} ${arg_SUBSETS})
  catch_discover_tests(${name} EXTRA_ARGS --warn NoTests TEST_LIST ${name}_tests PROPERTIES TIMEOUT 600)
  raycurve_test_labels(${name}_tests ${name} ${arg_SUBSETS})
endfunction()

# The labels of the tests that catch_discover_tests found into the list `tests`. Its PROPERTIES pass each
# value through lists, where a list of labels falls apart, so a file run by ctest after the discovered
# tests' own sets them.
function(raycurve_test_labels tests)
  set(file "${CMAKE_CURRENT_BINARY_DIR}/${tests}_labels.cmake")
  file(WRITE "${file}" "if(${tests})\n  set_tests_properties(\${${tests}} PROPERTIES LABELS \"${ARGN}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${file}")
endfunction()

raycurve_test(curve_test raycurve::core SUBSETS native)
raycurve_test(layout_test raycurve::core SUBSETS native)
raycurve_test(coherence_test raycurve::core)
raycurve_test(report_test raycurve::core)
target_compile_definitions(report_test PRIVATE RAYCURVE_CMAKE_COMMAND="${CMAKE_COMMAND}")  # runs cmake/build_commit.cmake
raycurve_test(topology_test raycurve::core)
raycurve_test(counters_test raycurve::core)
raycurve_test(selfcheck_test raycurve::core)
raycurve_test(render_test raycurve::core SUBSETS native threads)
raycurve_test(camera_test raycurve::core)
raycurve_test(geometry_test raycurve::core)
raycurve_test(transfer_test raycurve::core)
raycurve_test(volume_io_test raycurve::core raycurve_volume_formats)
raycurve_test(volume_test raycurve::core)
raycurve_test(suite_test raycurve::core)
raycurve_test(thesis_test raycurve::core SUBSETS threads)
raycurve_test(analysis_test raycurve::core)
raycurve_test(latency_test raycurve::core)
raycurve_test(report_read_test raycurve_test_reports)
raycurve_test(compare_test raycurve_test_reports)
raycurve_test(compare_json_test raycurve_test_reports)
raycurve_test(merge_test raycurve_test_reports)
raycurve_test(pool_test raycurve_test_reports)
raycurve_test(export_test raycurve::core)
raycurve_test(random_test raycurve::base)
raycurve_test(text_test raycurve::base)
raycurve_test(statistics_test raycurve::core)
raycurve_test(spec_test raycurve::sim)
raycurve_test(cache_test raycurve::sim SUBSETS native)
raycurve_test(hierarchy_test raycurve::sim raycurve_sim_reference raycurve::core SUBSETS native)
raycurve_test(trace_test raycurve::sim raycurve_sim_reference raycurve::core ZLIB::ZLIB SUBSETS native threads)
raycurve_test(sweep_test raycurve::sim raycurve_sim_reference raycurve::core SUBSETS native)
raycurve_test(distinct_test raycurve::sim raycurve::core SUBSETS native)
raycurve_test(partition_test raycurve::sim raycurve_sim_reference raycurve::core SUBSETS threads)
raycurve_test(cli_test raycurve::core)
add_dependencies(cli_test raycurve)
raycurve_test(crosscheck_test raycurve::core)
add_dependencies(crosscheck_test raycurve)
# A binary valgrind cannot run: instrumented by a sanitizer, or built for this CPU (AVX-512, maybe).
if(RAYCURVE_SANITIZE OR RAYCURVE_TSAN OR RAYCURVE_FUZZ)
  target_compile_definitions(crosscheck_test PRIVATE RAYCURVE_NO_VALGRIND="the sanitizer build's binary does not run under valgrind")
elseif(RAYCURVE_NATIVE)
  target_compile_definitions(crosscheck_test PRIVATE RAYCURVE_NO_VALGRIND="a -march=native binary may hold AVX-512, which valgrind cannot decode")
endif()

# The tests of the simulator and the renderer once more with the build's kernels alone (RAYCURVE_KERNELS=build):
# a CPU with AVX-512 otherwise runs only the simulator's Avx512 kernels and the x86-64-v4 native render
# (the extra argument makes the second discovery a file of its own).
foreach(name cache_test hierarchy_test sweep_test distinct_test render_test)
  get_property(labels TARGET ${name} PROPERTY RAYCURVE_TEST_LABELS)
  list(REMOVE_ITEM labels threads)  # ThreadSanitizer runs each program once: the kernels do not run threads
  catch_discover_tests(${name} TEST_PREFIX "build kernels: " EXTRA_ARGS --warn NoTests --use-colour no
                       TEST_LIST ${name}_kernel_tests PROPERTIES TIMEOUT 600 ENVIRONMENT RAYCURVE_KERNELS=build)
  raycurve_test_labels(${name}_kernel_tests ${labels})
endforeach()

find_package(Python3 REQUIRED COMPONENTS Interpreter)
# docs/reports.md's field reference names every field of reports/schema.json and no other, each described.
add_test(NAME check_report_fields
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/report_fields.py --check
                 ${PROJECT_SOURCE_DIR}/reports/schema.json ${PROJECT_SOURCE_DIR}/docs/reports.md)
set(test "report_fields.py finds a field missing, one without a description and one not in the schema")
add_test(NAME ${test} COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/report_fields.py --check
                              ${CMAKE_CURRENT_SOURCE_DIR}/docs/fields-schema.json
                              ${CMAKE_CURRENT_SOURCE_DIR}/docs/fields-mismatched.md)
set_tests_properties(${test} PROPERTIES PASS_REGULAR_EXPRESSION
  "report: b: no description\nreport: c.d: not documented\nreport: e: documented but not in the schema\nunit item: not documented")

# The simulator's AVX-512 translation unit defines its kernels alone (tests/check_kernels.py), and the check
# finds a leaked definition where there is one.
set(test "The AVX-512 translation unit of the simulator defines no function that another unit defines")
add_test(NAME ${test} COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_kernels.py
                              $<TARGET_OBJECTS:raycurve_sim> COMMAND_EXPAND_LISTS)
set(test "The x86-64-v4 render's object defines nothing global but its entry points, in no COMDAT group")
add_test(NAME ${test} COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_kernels.py --localized
                              ${PROJECT_BINARY_DIR}/src/render_wide_local.o _ZN8raycurve6detail18render_native_wide)
set(test "check_kernels.py --localized finds the globals of an object that objcopy did not localize")
add_test(NAME ${test} COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_kernels.py --localized
                              $<TARGET_OBJECTS:raycurve_render_wide> _ZN8raycurve6detail18render_native_wide)
set_tests_properties(${test} PROPERTIES PASS_REGULAR_EXPRESSION "global outside the entry points: _ZN8raycurve")
set(test "check_kernels.py names the definitions that leak out of the AVX-512 kernels")
add_test(NAME ${test} COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_kernels.py
                              --nm ${CMAKE_CURRENT_SOURCE_DIR}/kernels/leaky.nm)
set_tests_properties(${test} PROPERTIES PASS_REGULAR_EXPRESSION
  "defined outside the Avx512 kernels: raycurve::sim::CacheLevel::find_way\\(unsigned long, unsigned long\\) const\ndefined outside the Avx512 kernels: std::vector")

# Every benchmark program runs once, each benchmark for a minimal time (bench/smoke.py): not for its
# numbers, which are taken by hand on a quiet machine, but so that a benchmark whose setup breaks fails
# here rather than when someone next measures.
get_property(benchmark_programs GLOBAL PROPERTY RAYCURVE_BENCHMARK_PROGRAMS)  # bench/CMakeLists.txt
if(benchmark_programs)
  foreach(program ${benchmark_programs})
    set(test "Every benchmark of ${program} runs")
    add_test(NAME ${test} COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/bench/smoke.py
                                  $<TARGET_FILE:${program}>)
    set_tests_properties(${test} PROPERTIES TIMEOUT 600)
  endforeach()
endif()
