# Exit codes promised by firmware/signloc/tool.hpp: usage errors (unknown subcommand, missing
# or invalid option) exit kExitUsage = 2, not CLI11's own 105/106/...; --help and --version 0.
# Run by ctest as tool_usage with -DSIGNLOC -DEMULATOR -DSOURCE_DIR -DWORK_DIR.
function(expect_exit code)
  execute_process(COMMAND ${EMULATOR} ${SIGNLOC} ${ARGN}
                  RESULT_VARIABLE got OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT got STREQUAL "${code}")
    message(FATAL_ERROR "signloc ${ARGN}: exit ${got}, expected ${code}\n${out}\n${err}")
  endif()
  set(err "${err}" PARENT_SCOPE)
endfunction()

expect_exit(2 no-such-command)
expect_exit(2)                                   # a subcommand is required
expect_exit(2 localize)                          # required positional / options missing
if(NOT err MATCHES "required")
  message(FATAL_ERROR "missing option not explained:\n${err}")
endif()
expect_exit(2 selfcheck --no-such-flag)
expect_exit(2 selfcheck --iterations not-a-number)
expect_exit(2 localize x.mcap --map m --calib c --robot r -o o --particles 0)  # out of range
# The kidnap-recovery and negative-information options are range-checked, naming the option.
foreach(bad "--kidnap-sigma;-1" "--inject-after;0" "--unseen-likelihood;2")
  expect_exit(2 localize x.mcap --map m --calib c --robot r -o o ${bad})
  list(GET bad 0 option)
  if(NOT err MATCHES "${option}")
    message(FATAL_ERROR "localize ${bad}: the message does not name ${option}:\n${err}")
  endif()
endforeach()
expect_exit(0 --help)
expect_exit(0 --version)
expect_exit(0 localize --help)
