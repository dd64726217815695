# cmake -DRAYCURVE=<program> -DHELP2MAN=<help2man> -DOUT=<dir> -DINCLUDE=<h2m file> -P generate.cmake
# Writes OUT/raycurve.1 and OUT/raycurve-<sub>.1 for every subcommand in the "Subcommands:" list of
# `raycurve --help`.
file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT})
# Wide, so that no description wraps onto a line of its own.
execute_process(COMMAND ${CMAKE_COMMAND} -E env COLUMNS=200 ${RAYCURVE} --help OUTPUT_VARIABLE help
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${RAYCURVE} --help failed (${rc})")
endif()
string(REGEX REPLACE ".*\nSubcommands:\n" "\n" list "${help}")
# A subcommand's line starts with two spaces and its name; a wrapped description's, with more spaces.
string(REGEX MATCHALL "\n  [a-z][a-z-]*" names "${list}")
set(subs)
foreach(n IN LISTS names)
  string(STRIP "${n}" n)
  list(APPEND subs ${n})
endforeach()
if(NOT subs)
  message(FATAL_ERROR "no subcommands found in `${RAYCURVE} --help`")
endif()
set(env ${CMAKE_COMMAND} -E env COLUMNS=80)
execute_process(COMMAND ${env} ${HELP2MAN} --no-info --section=1 --include=${INCLUDE}
                        "--name=cache behaviour of space-filling-curve volume layouts, simulated and measured"
                        --output=${OUT}/raycurve.1 ${RAYCURVE}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "help2man failed on ${RAYCURVE} (${rc})")
endif()
foreach(sub IN LISTS subs)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env COLUMNS=200 ${RAYCURVE} --help OUTPUT_VARIABLE top)
  string(REGEX MATCH "\n  ${sub} +([^\n]*)" line "${top}")
  set(what "${CMAKE_MATCH_1}")
  execute_process(COMMAND ${env} ${HELP2MAN} --no-info --section=1 --include=${INCLUDE} "--name=${what}"
                          "--help-option=${sub} --help" --version-option=--version
                          --output=${OUT}/raycurve-${sub}.1 ${RAYCURVE}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "help2man failed on ${RAYCURVE} ${sub} (${rc})")
  endif()
endforeach()
