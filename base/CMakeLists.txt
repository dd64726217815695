# raycurve::base: what the simulator and the rest share and neither owns: text helpers (text.hpp) and
# reproducible random numbers (random.hpp). It depends on nothing.
add_library(raycurve_base src/text.cpp)
add_library(raycurve::base ALIAS raycurve_base)
target_include_directories(raycurve_base PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(raycurve_base PUBLIC cxx_std_20)
set_target_properties(raycurve_base PROPERTIES EXPORT_NAME base)
target_link_libraries(raycurve_base PRIVATE $<BUILD_INTERFACE:raycurve_flags>)
