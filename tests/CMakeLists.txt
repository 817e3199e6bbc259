find_package(GTest REQUIRED)
include(GoogleTest)

# Allocation accounting (replaces the global allocator): an OBJECT library so its definitions
# are always linked into the test binaries.
add_library(signloc_test_support OBJECT support/alloc_counter.cpp)
target_include_directories(signloc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(signloc_test_support PUBLIC Eigen3::Eigen GTest::gtest PRIVATE signloc_warnings)
target_compile_definitions(signloc_test_support PUBLIC EIGEN_RUNTIME_NO_MALLOC)

set(SIGNLOC_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

function(signloc_add_test_binary name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} signloc_test_support GTest::gtest_main
                        signloc_warnings)
  target_compile_definitions(${name} PRIVATE
    SIGNLOC_TEST_DATA_DIR="${SIGNLOC_TEST_DATA_DIR}" SIGNLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 300)
endfunction()

# Core unit tests: tests/core/**/*.cpp. Core tests compile like core (no exceptions, no RTTI)
# so they exercise the same code paths.
file(GLOB_RECURSE CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
signloc_add_test_binary(signloc_core_tests SOURCES ${CORE_TEST_SOURCES} LIBS signloc_core)

file(GLOB_RECURSE PLATFORM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/platform/*.cpp)
if(PLATFORM_TEST_SOURCES)
  signloc_add_test_binary(signloc_platform_tests SOURCES ${PLATFORM_TEST_SOURCES}
                          LIBS signloc_platform signloc_core)
  # Optional platform libraries: the libcamera backend and the onboard configuration parser.
  if(TARGET signloc_platform_libcamera)
    target_link_libraries(signloc_platform_tests PRIVATE signloc_platform_libcamera)
    add_dependencies(signloc_platform_tests signloc_libcamera)  # the plugin loader's tests
    target_compile_definitions(signloc_platform_tests PRIVATE
                               SIGNLOC_LIBCAMERA_PLUGIN_DIR="$<TARGET_FILE_DIR:signloc_libcamera>")
  endif()
  if(TARGET signloc_platform_config)
    target_link_libraries(signloc_platform_tests PRIVATE signloc_platform_config)
  endif()
endif()

# The core library references no heap (or exception) functions at all.
add_test(NAME core_has_no_heap_references
         COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIBRARY=$<TARGET_FILE:signloc_core>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake)

# Worst-case stack per thread entry, from GCC's frame sizes and call graph of this build
# (scripts/stack-budget; docs/realtime.md). Each entry is a function a thread runs: the sensor
# threads (SensorThread::run -> CameraThread / EncoderThread::step -> the camera or encoder
# backend, resolved through their virtual calls) and the localizer's and the slam mapper's
# handlers on signlocd's main loop, plus core's own entry points for programs that call core directly. The limit of 32 KiB is
# the budget a thread of the daemon is held to (its stack is the 8 MiB default; 32 KiB also fits
# a small RTOS-style stack); a call outside the tree (libc, libstdc++, libv4l2) is charged 1 KiB.
# Bounded recursion: std::map copy/erase of recording metadata (red-black tree height <= 64).
# Bounded alloca: std::to_string of a floating-point value (libstdc++'s __to_xstring allocas
# max_exponent10 + 20 = 328 bytes for a double) in device messages.
find_package(Python3 COMPONENTS Interpreter)
# The checker on a hand-written call graph (tests/data/stack_budget/graph.ci) whose depths are
# known: target_clones dispatch (deepest clone), <built-in> and external charges, a resolved and
# an unresolved indirect call, declared and undeclared recursion, an unbounded dynamic frame, and
# an entry that matches nothing.
if(Python3_FOUND)
  set(_sb ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/stack-budget ${SIGNLOC_TEST_DATA_DIR}/stack_budget)
  add_test(NAME stack_budget_checker_at_limit COMMAND ${_sb} --entry "^void entry=464")
  set_tests_properties(stack_budget_checker_at_limit PROPERTIES PASS_REGULAR_EXPRESSION "ok +464 B")
  add_test(NAME stack_budget_checker_over_limit COMMAND ${_sb} --entry "^void entry=463")
  set_tests_properties(stack_budget_checker_over_limit PROPERTIES WILL_FAIL TRUE)
  add_test(NAME stack_budget_checker_resolves_indirect
           COMMAND ${_sb} --entry "virtual_caller=4016" --resolve "virtual_caller=Impl::next")
  set_tests_properties(stack_budget_checker_resolves_indirect PROPERTIES PASS_REGULAR_EXPRESSION "ok +4016 B")
  add_test(NAME stack_budget_checker_undeclared_recursion COMMAND ${_sb} --entry "rec\\(\\)=100000")
  set_tests_properties(stack_budget_checker_undeclared_recursion PROPERTIES WILL_FAIL TRUE)
  add_test(NAME stack_budget_checker_declared_recursion
           COMMAND ${_sb} --entry "rec\\(\\)=400" --recursion "rec\\(\\)=10")
  set_tests_properties(stack_budget_checker_declared_recursion PROPERTIES PASS_REGULAR_EXPRESSION "ok +400 B")
  add_test(NAME stack_budget_checker_unbounded_frame COMMAND ${_sb} --entry "alloca_user=100000")
  set_tests_properties(stack_budget_checker_unbounded_frame PROPERTIES WILL_FAIL TRUE)
  add_test(NAME stack_budget_checker_declared_dynamic_frame
           COMMAND ${_sb} --entry "alloca_user=548" --dynamic "alloca_user=100")
  set_tests_properties(stack_budget_checker_declared_dynamic_frame PROPERTIES PASS_REGULAR_EXPRESSION "ok +548 B")
  add_test(NAME stack_budget_checker_unknown_entry COMMAND ${_sb} --entry "no_such_function=1")
  set_tests_properties(stack_budget_checker_unknown_entry PROPERTIES WILL_FAIL TRUE)
  # scripts/arm-profile's readers on canned outputs of its qemu plugin and of callgrind (compressed
  # names, a call's inclusive cost line that is not the caller's own).
  add_test(NAME arm_profile_parsers
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/arm-profile
                   --parse-blocks ${SIGNLOC_TEST_DATA_DIR}/arm_profile/blocks.txt
                   --parse-callgrind ${SIGNLOC_TEST_DATA_DIR}/arm_profile/callgrind.out)
  set_tests_properties(arm_profile_parsers PROPERTIES PASS_REGULAR_EXPRESSION
                       "blocks: 3 blocks, 3000057 instructions\ncallgrind: 3 functions, 1130 instructions; hottest work\\(int\\) 1000 \\(3 calls")
endif()
if(SIGNLOC_STACK_USAGE AND Python3_FOUND)
  set(SIGNLOC_STACK_LIMIT_BYTES 32768)
  set(_entries
    "SensorThread::run\\("
    "CameraThread::step\\("
    "EncoderThread::step\\("
    "firmware::Localizer::on(Frame|WheelTicks|VisualOdometry)\\("
    "firmware::SlamMapper::(onFrame|onWheelTicks|onVisualOdometry|map)\\("
    "signloc::SlamSmoother::smooth\\("
    "signloc::FastSlam::(observe|predictDt)\\("
    "signloc::Detector::detect\\("
    "signloc::SiftDetector::detect\\("
    "signloc::ParticleFilter::(predict|predictDt|correct|resampleIfNeeded)\\(")
  set(_entry_args)
  foreach(_e IN LISTS _entries)
    list(APPEND _entry_args --entry "${_e}=${SIGNLOC_STACK_LIMIT_BYTES}")
  endforeach()
  add_test(NAME stack_budget
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/stack-budget ${PROJECT_BINARY_DIR}
                   ${_entry_args}
                   --resolve "CameraThread::step=(Camera::next|Processor::process)\\("
                   --resolve "EncoderThread::step=Encoder::(read|next|poll)"
                   --resolve "SensorThread::run=Thread::step\\("
                   --recursion "_Rb_tree.*::_M_(copy|erase)=64"
                   --dynamic "__to_xstring=512")
endif()

# Command-line tool behaviour (run through the cross emulator when cross-compiling).
if(SIGNLOC_BUILD_FIRMWARE)
  add_test(NAME tool_selfcheck COMMAND signloc selfcheck --iterations 10)
  set_tests_properties(tool_selfcheck PROPERTIES PASS_REGULAR_EXPRESSION "selfcheck: PASS")
  add_test(NAME tool_help_lists_subcommands COMMAND signloc --help)
  set_tests_properties(tool_help_lists_subcommands PROPERTIES PASS_REGULAR_EXPRESSION "selfcheck")
  add_test(NAME tool_profile_report COMMAND signloc --profile selfcheck --iterations 5)
  set_tests_properties(tool_profile_report PROPERTIES PASS_REGULAR_EXPRESSION "selfcheck.fill +elapsed +5 ")
  add_test(NAME tool_unknown_subcommand_fails COMMAND signloc no-such-command)
  set_tests_properties(tool_unknown_subcommand_fails PROPERTIES WILL_FAIL TRUE)
  file(GLOB_RECURSE FIRMWARE_TEST_SCRIPTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/firmware/*.cmake)
  foreach(script IN LISTS FIRMWARE_TEST_SCRIPTS)
    get_filename_component(stem ${script} NAME_WE)
    add_test(NAME tool_${stem}
             COMMAND ${CMAKE_COMMAND} -DSIGNLOC=$<TARGET_FILE:signloc>
                     "-DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR}"
                     -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work/${stem}
                     -P ${script})
  endforeach()
  # Under qemu-user, tool_localize (simulate, localize, map, slam, kidnap and the error cases on one
  # log) takes ~5 min on an idle 2-core host and more than the presets' 600 s when it is loaded.
  if(CMAKE_CROSSCOMPILING_EMULATOR AND TEST tool_localize)
    set_tests_properties(tool_localize PROPERTIES TIMEOUT 1800)
  endif()
endif()

# Foxglove: the npm clients decode tool_localize's result.mcap and the simulated log.mcap
# (tests/foxglove/run_decode.sh; SKIP without node or without `npm ci` there, scripts/setup).
if(SIGNLOC_BUILD_FIRMWARE)
  add_test(NAME foxglove_decode_mcap
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/run_decode.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/work/localize)
  set_tests_properties(tool_localize PROPERTIES FIXTURES_SETUP foxglove_result)
  set_tests_properties(foxglove_decode_mcap PROPERTIES FIXTURES_REQUIRED foxglove_result
                       SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS foxglove)
endif()

# A tiny external project finds the installed package and links signloc::core.
add_test(NAME install_and_consume_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-consumer
                 -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
                 "-DTOOLCHAIN=${CMAKE_TOOLCHAIN_FILE}" -DGENERATOR=${CMAKE_GENERATOR}
                 "-DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR}"
                 "-DLINK_FLAGS=$<$<BOOL:${SIGNLOC_SANITIZE}>:-fsanitize=address,undefined>"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_consumer.cmake)
set_tests_properties(install_and_consume_package PROPERTIES TIMEOUT 300 LABELS install)

# Kernel-driver VM tests (label vm; see tests/vm/CMakeLists.txt and scripts/test-vm).
add_subdirectory(vm)

# signlocd behaviour (config errors, SIGTERM, status output), through the emulator in cross builds.
if(SIGNLOC_BUILD_FIRMWARE)
  string(REPLACE ";" " " SIGNLOC_EMULATOR_STRING "${CMAKE_CROSSCOMPILING_EMULATOR}")
  add_test(NAME signlocd_daemon
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/run_daemon_tests.sh $<TARGET_FILE:signlocd>
                   ${CMAKE_CURRENT_BINARY_DIR}/work/signlocd ${PROJECT_SOURCE_DIR})
  # RUN_SERIAL: the suite runs tests in parallel (scripts/test), and this one waits on the
  # daemon's status lines with deadlines.
  set_tests_properties(signlocd_daemon PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE
                       ENVIRONMENT "EMULATOR=${SIGNLOC_EMULATOR_STRING}")
  # systemd watchdog through the sd_notify socket protocol (signlocd speaks it itself).
  add_test(NAME signlocd_watchdog
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/watchdog_test.py
                   $<TARGET_FILE:signlocd> ${CMAKE_CURRENT_BINARY_DIR}/work/signlocd_watchdog)
  set_tests_properties(signlocd_watchdog PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE
                       ENVIRONMENT "EMULATOR=${SIGNLOC_EMULATOR_STRING}")
endif()

# The systemd unit's sandboxing: systemd's own exposure score (0 = locked down, 10 = exposed) must
# stay at or below 2.0 ("OK"); offline, so it needs no running systemd.
find_program(SIGNLOC_SYSTEMD_ANALYZE systemd-analyze)
if(SIGNLOC_BUILD_FIRMWARE AND SIGNLOC_SYSTEMD_ANALYZE)
  add_test(NAME signlocd_unit_security
           COMMAND ${SIGNLOC_SYSTEMD_ANALYZE} security --offline=yes --threshold=20 --no-pager
                   ${PROJECT_SOURCE_DIR}/firmware/signlocd/signlocd.service)
  set_tests_properties(signlocd_unit_security PROPERTIES TIMEOUT 60 LABELS install)
endif()

# signlocd on a replayed recording (tests/signlocd/run_replay_tests.sh): live localization
# against ground truth, and kill -9 of the live recorder. Host builds only: under qemu-user the
# detector would not keep up with the recording's pace. One simulated run serves both.
if(SIGNLOC_BUILD_FIRMWARE AND NOT CMAKE_CROSSCOMPILING)
  set(SIGNLOCD_REPLAY_ARGS $<TARGET_FILE:signloc> $<TARGET_FILE:signlocd>
      ${CMAKE_CURRENT_BINARY_DIR}/work/signlocd_replay ${PROJECT_SOURCE_DIR})
  foreach(mode simulate localize kill9 slam)
    add_test(NAME signlocd_replay_${mode}
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/run_replay_tests.sh ${mode}
                     ${SIGNLOCD_REPLAY_ARGS})
    set_tests_properties(signlocd_replay_${mode} PROPERTIES TIMEOUT 120)
  endforeach()
  set_tests_properties(signlocd_replay_simulate PROPERTIES FIXTURES_SETUP signlocd_replay_run)
  # RUN_SERIAL: live replay at the recording's pace needs a core of its own (the suite runs
  # the other tests in parallel, scripts/test).
  set_tests_properties(signlocd_replay_localize signlocd_replay_kill9 signlocd_replay_slam PROPERTIES
                       FIXTURES_REQUIRED signlocd_replay_run RUN_SERIAL TRUE)
  # Fault injection (tests/signlocd/run_fault_tests.sh, docs/platform.md fault table): one test
  # per fault, each asserting its status-line counter, survival and no loss of recorded data,
  # on the same simulated run (replayed at 4-8x; the daemon mostly sleeps). RUN_SERIAL only
  # where wall-clock gaps are asserted (stall limits, status periods): a starved loop would look
  # like a stalled sensor.
  foreach(fault camera_unplug camera_stall encoder_stop tick_wrap32 tick_wrap64 stamps nonfinite
          disk_full read_only sigkill sighup)
    add_test(NAME signlocd_fault_${fault}
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/signlocd/run_fault_tests.sh ${fault}
                     ${SIGNLOCD_REPLAY_ARGS})
    set_tests_properties(signlocd_fault_${fault} PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77
                         FIXTURES_REQUIRED signlocd_replay_run)
  endforeach()
  set_tests_properties(signlocd_fault_camera_stall signlocd_fault_encoder_stop
                       signlocd_fault_sighup PROPERTIES RUN_SERIAL TRUE)
  # The live stream with real clients (tests/foxglove/live_client.js): the @foxglove/ws-protocol
  # client decodes every channel against its advertised schema; a stalled client neither blocks
  # the daemon nor grows its memory. SKIP without node or the npm packages (scripts/setup).
  add_test(NAME signlocd_live_stream
           COMMAND sh -c "command -v node >/dev/null || { echo 'SKIP: node is not installed'; exit 77; }; exec node \"$@\"" sh
                   ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/live_client.js $<TARGET_FILE:signlocd>
                   ${CMAKE_CURRENT_BINARY_DIR}/work/signlocd_replay/run ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/work/signlocd_live_stream)
  set_tests_properties(signlocd_live_stream PROPERTIES FIXTURES_REQUIRED signlocd_replay_run
                       RUN_SERIAL TRUE SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS foxglove
                       ENVIRONMENT "SIGNLOC_SANITIZE=$<BOOL:${SIGNLOC_SANITIZE}>")
endif()

# ThreadSanitizer (preset host-tsan, option SIGNLOC_TSAN): the tests of the threaded code, label
# "threads": the SPSC queue and the sensor threads (signloc_threads_tests, built only here: the
# same sources also run in signloc_core_tests / signloc_platform_tests) and signlocd itself.
# scripts/test builds just these targets for the stage.
if(SIGNLOC_TSAN)
  add_executable(signloc_threads_tests core/concurrency/test_spsc_queue.cpp
                                       platform/test_sensor_threads.cpp)
  # Without signloc_test_support: its malloc replacement runs before TSan's runtime is up.
  target_include_directories(signloc_threads_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(signloc_threads_tests PRIVATE signloc_platform signloc_core
                        GTest::gtest_main signloc_warnings)
  target_compile_definitions(signloc_threads_tests PRIVATE
    SIGNLOC_TEST_DATA_DIR="${SIGNLOC_TEST_DATA_DIR}" SIGNLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(signloc_threads_tests DISCOVERY_TIMEOUT 120
                       PROPERTIES TIMEOUT 300 LABELS threads)
  if(TARGET signlocd)
    set_tests_properties(signlocd_daemon signlocd_watchdog PROPERTIES LABELS threads)
  endif()
endif()

# Firmware unit tests: tests/firmware/*.cpp -> signloc_firmware_tests (the localizer pipeline,
# fed frames rendered by the simulator; the *.cmake scripts there are the tool tests above).
file(GLOB FIRMWARE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/firmware/*.cpp)
if(SIGNLOC_BUILD_FIRMWARE AND FIRMWARE_TEST_SOURCES)
  signloc_add_test_binary(signloc_firmware_tests SOURCES ${FIRMWARE_TEST_SOURCES}
                          LIBS signloc_localizer signloc_sim signloc_platform signloc_core)
endif()

# Image I/O tests encode PNG/JPEG files at test time with stb_image_write (signloc::stb).
if(TARGET signloc_platform_tests)
  target_link_libraries(signloc_platform_tests PRIVATE signloc::stb)
endif()

# Simulation-backed tests (renderer, golden rendered frames through the detector):
# tests/sim/**/*.cpp -> signloc_sim_tests, linked with signloc_sim.
file(GLOB_RECURSE SIM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp)
if(SIM_TEST_SOURCES)
  signloc_add_test_binary(signloc_sim_tests SOURCES ${SIM_TEST_SOURCES}
                          LIBS signloc_sim signloc_platform signloc_core)
endif()

# The .deb (CPack) installs into a clean root with dpkg --root (cross builds: arm64 / armhf).
set(SIGNLOC_DEB_ARCH "")
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(SIGNLOC_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^armv7")
  set(SIGNLOC_DEB_ARCH armhf)
endif()
if(SIGNLOC_BUILD_FIRMWARE AND SIGNLOC_DEB_ARCH)
  add_test(NAME deb_installs_into_clean_root
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/deb_install.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/work/deb ${SIGNLOC_DEB_ARCH})
  set_tests_properties(deb_installs_into_clean_root PROPERTIES TIMEOUT 300 LABELS install
                       ENVIRONMENT "EMULATOR=${SIGNLOC_EMULATOR_STRING}")
endif()

# stb_image_write's JPEG encoder (a system header, used only to make test inputs) left-shifts
# negative values; UBSan would report that third-party code, not ours.
if(SIGNLOC_SANITIZE AND TARGET signloc_platform_tests)
  set_source_files_properties(platform/test_image_io.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=shift)
endif()

# LD_PRELOAD allocation counter for a running signlocd (scripts/memory-budget); not a test.
if(NOT SIGNLOC_SANITIZE AND CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_library(signloc_alloc_trace MODULE support/alloc_trace_preload.c)
endif()
