# libFuzzer harnesses (option SIGNLOC_FUZZ, preset host-fuzz: clang, ASan + UBSan, coverage
# instrumentation of all project code). One executable per parser or decoder that takes bytes
# from outside: fuzz_<name> from fuzz_<name>.cpp, seeds in corpus/<name>/.
#
# ctest runs each harness once over its committed corpus (every seed and every regression
# input replayed) and then fuzzes for SIGNLOC_FUZZ_SECONDS more; new inputs go to a scratch
# directory in the build tree, never into the committed corpus. Long runs: scripts/fuzz.
set(SIGNLOC_FUZZ_SECONDS 4 CACHE STRING "Seconds each harness fuzzes in ctest after the corpus replay")
set(SIGNLOC_FUZZ_HARNESSES
    mcap_file mcap_records calibration run_files onboard_config scenario sign_spec perceptron
    image_decode pixel_convert detect)
# SIFT's pixel loops without comparison tracing (-fsanitize-coverage=trace-cmp, part of
# fuzzer-no-link): its hooks on their loop-bound compares took two thirds of fuzz_detect's time
# and guide nothing (the compared values are image sizes, not input bytes). Edge coverage, ASan
# and UBSan stay.
set_property(SOURCE ${PROJECT_SOURCE_DIR}/core/src/features/sift.cpp
             DIRECTORY ${PROJECT_SOURCE_DIR}/core APPEND PROPERTY COMPILE_OPTIONS
             -fno-sanitize-coverage=trace-cmp)
foreach(name IN LISTS SIGNLOC_FUZZ_HARNESSES)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE signloc_sim signloc_platform_config signloc_platform
                        signloc_warnings)
  target_compile_definitions(fuzz_${name} PRIVATE SIGNLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz_${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_short.sh $<TARGET_FILE:fuzz_${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${SIGNLOC_FUZZ_SECONDS}
                   ${CMAKE_CURRENT_BINARY_DIR}/scratch/${name})
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
