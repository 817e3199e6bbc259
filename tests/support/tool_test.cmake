# Helpers for the CLI test scripts in tests/firmware/ (run with cmake -P by ctest, which passes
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
