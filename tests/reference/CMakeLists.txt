# The simulator's oracle and its test traces, for the tests, the benchmarks and the fuzz targets:
# reference_sim.hpp, the plain reference simulator that the fast one must equal, and sim_traces.hpp, the
# structured and random traces they are compared on.
add_library(raycurve_sim_reference INTERFACE)
target_include_directories(raycurve_sim_reference INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(raycurve_sim_reference INTERFACE raycurve::sim)
