# `signloc bench pf` runs the particle filter's full step and prints ns per particle per step;
# bad flags are usage errors; `bench` alone asks for a benchmark name.
# EMULATOR is empty on the host and a CMake list (qemu + its flags) in the cross presets.

execute_process(COMMAND ${EMULATOR} ${SIGNLOC} bench pf --particles 300 --steps 5 --beacons 3
                        --solutions 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "bench pf failed (${rc}): ${out} ${err}")
endif()
if(NOT out MATCHES "particles 300 +ns/particle/step [0-9.]+ +resamples [0-9]+ +candidate beacons 3")
  message(FATAL_ERROR "unexpected bench pf output: ${out}")
endif()

execute_process(COMMAND ${EMULATOR} ${SIGNLOC} bench pf --particles 0
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "bench pf --particles 0 should fail: ${out}")
endif()
execute_process(COMMAND ${EMULATOR} ${SIGNLOC} bench pf --solutions 5
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "bench pf --solutions 5 should fail: ${out}")
endif()
execute_process(COMMAND ${EMULATOR} ${SIGNLOC} bench
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "bench without a benchmark name should fail: ${out}")
endif()
