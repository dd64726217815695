# raycurve::core: curves, layouts, studies, reports. Everything the CLI, benchmarks and tests share.
add_library(raycurve_core
  curve.cpp
  layout.cpp
  coherence.cpp
  report.cpp
  topology.cpp
  counters.cpp
  volume.cpp
  volume_io.cpp
  camera.cpp
  transfer.cpp
  render.cpp
  suite.cpp
  selfcheck.cpp
  latency.cpp
  thesis.cpp
  analysis.cpp
  compare.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/build_commit.cpp
)
add_library(raycurve::core ALIAS raycurve_core)
# The commit reports name (context.git_commit), taken when the program is built rather than when it
# runs, so that it names what was compiled: at every build cmake/build_commit.cmake rewrites
# build_commit.cpp if the commit or the state of the compiled files changed, and only then is it
# recompiled.
add_custom_target(raycurve_build_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/build_commit.cpp
          -P ${PROJECT_SOURCE_DIR}/cmake/build_commit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build_commit.cpp
  COMMENT "Recording the source commit"
  VERBATIM)
add_dependencies(raycurve_core raycurve_build_commit)
target_include_directories(raycurve_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(raycurve_core PUBLIC raycurve_flags raycurve::sim nlohmann_json::nlohmann_json PRIVATE PkgConfig::HWLOC raycurve_pfm PNG::PNG raycurve_volume_formats Threads::Threads ${CMAKE_DL_LIBS})
target_compile_definitions(raycurve_core PRIVATE
  RAYCURVE_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  RAYCURVE_BUILD_FLAGS="${RAYCURVE_BUILD_FLAGS}"
  RAYCURVE_VERSION="${PROJECT_VERSION}")

# The command-line program; one file per subcommand in cli/.
# The subcommands as a library, so that the fuzz targets parse command lines exactly as the program does.
add_library(raycurve_cli STATIC
  cli/cli.cpp
  cli/run.cpp
  cli/curve.cpp
  cli/coherence.cpp
  cli/simulate.cpp
  cli/probe.cpp
  cli/compare.cpp
  cli/render.cpp
)
target_include_directories(raycurve_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
# Compiled as two unity files of four subcommands each: every file that includes CLI11 (2.1, header-only)
# compiles all of its inline code again, 10-15 s at -O3, which had made the eight files of cli/ take about
# 200 s of a build's compile time (60 s as two). Names private to one file must therefore differ between
# the files of cli/.
set_target_properties(raycurve_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
target_link_libraries(raycurve_cli PUBLIC raycurve::core raycurve::sim CLI11::CLI11)
add_executable(raycurve cli/main.cpp)
target_link_libraries(raycurve PRIVATE raycurve_cli)
