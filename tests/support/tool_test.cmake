# Functions for the CLI test scripts in tests/firmware/ (run with cmake -P by ctest, which passes
# -DSIGNLOC -DEMULATOR -DSOURCE_DIR -DWORK_DIR). include() this file; not a test by itself.

# run(<expected exit code> <signloc arguments>...): runs `${EMULATOR} ${SIGNLOC} args`, sets
# `out` and `err` in the caller, and fails the test when the exit code differs.
function(run expect_code)
  execute_process(COMMAND ${EMULATOR} ${SIGNLOC} ${ARGN}
                  RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  set(out "${out}" PARENT_SCOPE)
  set(err "${err}" PARENT_SCOPE)
  if(NOT code STREQUAL "${expect_code}")
    message(FATAL_ERROR "signloc ${ARGN}: exit ${code}, expected ${expect_code}\n${out}\n${err}")
  endif()
endfunction()

# expect_match(<text> <regex> <what>): fails the test, naming <what>, when <text> does not match.
function(expect_match text regex what)
  if(NOT text MATCHES "${regex}")
    message(FATAL_ERROR "${what}: expected /${regex}/ in:\n${text}")
  endif()
endfunction()

# run_tool(<rc var> <stdout var> <stderr var> <signloc arguments>...): runs
# `${EMULATOR} ${SIGNLOC} args` and returns its exit code and output without judging them.
function(run_tool out_rc out_stdout out_stderr)
  execute_process(COMMAND ${EMULATOR} ${SIGNLOC} ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE so
                  ERROR_VARIABLE se)
  set(${out_rc} ${rc} PARENT_SCOPE)
  set(${out_stdout} "${so}" PARENT_SCOPE)
  set(${out_stderr} "${se}" PARENT_SCOPE)
endfunction()

# expect_rejected(<what> <fragments> <signloc arguments>...): the command must exit with 3
# (kExitBadInput) and its stderr must contain every string of the ;-list <fragments> (the input's
# name, the problem); <what> names the case in the failure message.
function(expect_rejected what fragments)
  run_tool(rc so se ${ARGN})
  if(NOT rc EQUAL 3)
    message(FATAL_ERROR "${what}: exit code ${rc}, expected 3\n${so}\n${se}")
  endif()
  foreach(fragment IN LISTS fragments)
    string(FIND "${se}" "${fragment}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "${what}: message lacks '${fragment}': ${se}")
    endif()
  endforeach()
  message(STATUS "ok: ${what} -> ${se}")
endfunction()
