# What `cmake --install` puts under the prefix: the raycurve program and its man pages, the headers of
# raycurve::core and raycurve::base (include/raycurve) and raycurve::sim (include/raycurve/sim), the three
# static libraries with the CMake package raycurve (find_package(raycurve) gives raycurve::core,
# raycurve::sim and raycurve::base, which both use) and the
# pkg-config modules raycurve and raycurve-sim. The libraries' interfaces carry C++20 and their include
# directory only: none of this project's warnings or -march flags.
include(CMakePackageConfigHelpers)

install(TARGETS raycurve RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/raycurve ${PROJECT_SOURCE_DIR}/sim/include/raycurve
                  ${PROJECT_SOURCE_DIR}/base/include/raycurve
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
# The static libraries' private dependencies travel in the export as link-only entries: the two local
# interface targets go with them (as raycurve::pfm and raycurve::volume_formats), and raycurveConfig.cmake
# finds the imported ones again.
set_target_properties(raycurve_pfm PROPERTIES EXPORT_NAME pfm)
set_target_properties(raycurve_volume_formats PROPERTIES EXPORT_NAME volume_formats)
install(TARGETS raycurve_base raycurve_sim raycurve_core raycurve_pfm raycurve_volume_formats EXPORT raycurveTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(_rc_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/raycurve)
install(EXPORT raycurveTargets NAMESPACE raycurve:: DESTINATION ${_rc_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/raycurveConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/raycurveConfig.cmake INSTALL_DESTINATION ${_rc_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/raycurveConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/raycurveConfig.cmake ${PROJECT_BINARY_DIR}/raycurveConfigVersion.cmake
        DESTINATION ${_rc_cmake_dir})

# pkg-config: the libraries are static, so their own dependencies are under Requires and Libs. The prefix is the .pc file's own place, so that an install under any
# --prefix (or moved) finds its libraries and headers.
file(RELATIVE_PATH _rc_pc_up /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
string(REGEX REPLACE "/$" "" _rc_pc_up "${_rc_pc_up}")
set(RAYCURVE_PC_PREFIX "\${pcfiledir}/${_rc_pc_up}")
foreach(_rc_pc raycurve raycurve-sim)
  configure_file(${PROJECT_SOURCE_DIR}/cmake/${_rc_pc}.pc.in ${PROJECT_BINARY_DIR}/${_rc_pc}.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/${_rc_pc}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endforeach()
