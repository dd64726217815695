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
  report_read.cpp
  compare.cpp
  compare_json.cpp
  merge.cpp
  pool.cpp
  crosscheck.cpp
  export.cpp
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
target_include_directories(raycurve_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(raycurve_core PUBLIC cxx_std_20)
set_target_properties(raycurve_core PROPERTIES EXPORT_NAME core)
target_link_libraries(raycurve_core PUBLIC raycurve::base raycurve::sim nlohmann_json::nlohmann_json
                                    PRIVATE $<BUILD_INTERFACE:raycurve_flags> PkgConfig::HWLOC raycurve_pfm PNG::PNG
                                            raycurve_volume_formats Threads::Threads ${CMAKE_DL_LIBS})
# The native render once more for x86-64-v4 (render_wide.hpp). Its object's symbols are made local but for
# the entry points, and its sections leave their COMDAT groups, so that the linker keeps what it compiled
# for this object alone: no function compiled for AVX-512 there stands in for another file's copy.
add_library(raycurve_render_wide OBJECT render_wide.cpp)
target_include_directories(raycurve_render_wide PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(raycurve_render_wide PRIVATE raycurve_flags raycurve::sim nlohmann_json::nlohmann_json)
# Inline variables as weak symbols, not GNU unique ones, which objcopy leaves global.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(raycurve_render_wide PRIVATE -fno-gnu-unique)
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND NOT RAYCURVE_NATIVE)
  target_compile_options(raycurve_render_wide PRIVATE -march=x86-64-v4 -mtune=znver3)
endif()
set(_rc_wide ${CMAKE_CURRENT_BINARY_DIR}/render_wide_local.o)
add_custom_command(OUTPUT ${_rc_wide}
  COMMAND ${CMAKE_OBJCOPY} --remove-section=.group --wildcard
          --keep-global-symbol=_ZN8raycurve6detail18render_native_wide*
          $<TARGET_OBJECTS:raycurve_render_wide> ${_rc_wide}
  DEPENDS raycurve_render_wide $<TARGET_OBJECTS:raycurve_render_wide>
  COMMENT "Localizing the x86-64-v4 render's symbols"
  VERBATIM)
set_source_files_properties(${_rc_wide} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
target_sources(raycurve_core PRIVATE ${_rc_wide})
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
  cli/crosscheck.cpp
  cli/summary.cpp
)
target_include_directories(raycurve_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
# Compiled as two unity files (five files of cli/ each): every file that includes CLI11 (2.1,
# header-only) compiles all of its inline code again, 10-15 s at -O3, which had made the eight files of
# cli/ take about 200 s of a build's compile time (60 s as two). Names private to one file must therefore
# differ between the files of cli/.
set_target_properties(raycurve_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 5)
target_link_libraries(raycurve_cli PUBLIC raycurve_flags raycurve::core raycurve::sim CLI11::CLI11)
add_executable(raycurve cli/main.cpp)
target_link_libraries(raycurve PRIVATE raycurve_cli)
