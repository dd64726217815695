# Man pages, made from the program's own --help and --version by help2man at build time: raycurve(1) and
# raycurve-SUBCOMMAND(1) for each subcommand that `raycurve --help` lists (man/generate.cmake), so that
# they say what the built program does. Installed to share/man/man1.
option(RAYCURVE_MAN "Generate the man pages with help2man and install them" ${PROJECT_IS_TOP_LEVEL})
if(NOT RAYCURVE_MAN)
  return()
endif()
find_program(HELP2MAN help2man REQUIRED)
set(_rc_man_dir ${CMAKE_CURRENT_BINARY_DIR}/man1)
add_custom_command(
  OUTPUT ${_rc_man_dir}/raycurve.1
  COMMAND ${CMAKE_COMMAND} -DRAYCURVE=$<TARGET_FILE:raycurve> -DHELP2MAN=${HELP2MAN} -DOUT=${_rc_man_dir}
          -DINCLUDE=${CMAKE_CURRENT_SOURCE_DIR}/raycurve.h2m -P ${CMAKE_CURRENT_SOURCE_DIR}/generate.cmake
  DEPENDS raycurve ${CMAKE_CURRENT_SOURCE_DIR}/generate.cmake ${CMAKE_CURRENT_SOURCE_DIR}/raycurve.h2m
  COMMENT "Generating the man pages (help2man)"
  VERBATIM)
add_custom_target(raycurve_man ALL DEPENDS ${_rc_man_dir}/raycurve.1)
if(RAYCURVE_INSTALL)
  install(DIRECTORY ${_rc_man_dir}/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 FILES_MATCHING PATTERN "*.1")
endif()
