# Benchmarks print figures; they never fail on a slow machine. Run: build/<preset>/benchmarks/...
find_package(benchmark REQUIRED)
file(GLOB SIGNLOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS SIGNLOC_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE signloc_platform signloc_core benchmark::benchmark signloc_warnings)
endforeach()

# Detector evaluation renders its own held-out scenes: needs the simulator.
foreach(name IN ITEMS bench_detector bench_ground_vo bench_frame_budget)
  if(TARGET ${name})
    target_link_libraries(${name} PRIVATE signloc_sim)
    target_compile_definitions(${name} PRIVATE SIGNLOC_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endforeach()

# bench_localize_frames replays a recording through the firmware's localizer.
if(TARGET bench_localize_frames AND TARGET signloc_localizer)
  target_link_libraries(bench_localize_frames PRIVATE signloc_localizer)
  target_compile_definitions(bench_localize_frames PRIVATE SIGNLOC_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
elseif(TARGET bench_localize_frames)
  set_target_properties(bench_localize_frames PROPERTIES EXCLUDE_FROM_ALL TRUE)
endif()

# bench_p3p: the seeded P3P problem sets are shared with the tests (tests/support/p3p_problems.hpp);
# optionally compares against OpenCV's cv::solveP3P (benchmark-only dependency, never core).
if(TARGET bench_p3p)
  target_include_directories(bench_p3p PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  if(SIGNLOC_WITH_OPENCV_BENCH AND NOT CMAKE_CROSSCOMPILING)
    find_package(OpenCV QUIET COMPONENTS core calib3d)
    if(OpenCV_FOUND)
      target_include_directories(bench_p3p SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
      target_link_libraries(bench_p3p PRIVATE ${OpenCV_LIBS})
      target_compile_definitions(bench_p3p PRIVATE SIGNLOC_HAVE_OPENCV=1)
    endif()
  endif()
endif()

# bench_sift compares against OpenCV's SIFT when OpenCV is installed (host builds only).
if(TARGET bench_sift AND SIGNLOC_WITH_OPENCV_BENCH AND NOT CMAKE_CROSSCOMPILING)
  find_package(OpenCV QUIET COMPONENTS core imgproc features2d)
  if(OpenCV_FOUND)
    target_link_libraries(bench_sift PRIVATE ${OpenCV_LIBS})
    target_compile_definitions(bench_sift PRIVATE SIGNLOC_HAVE_OPENCV=1)
    message(STATUS "bench_sift: comparing against OpenCV ${OpenCV_VERSION}")
  endif()
endif()

# The pair-option benchmarks (bench_args.hpp) print their usage for --help and refuse an unknown
# option or one left without its value, before any work.
foreach(name IN ITEMS bench_detector bench_frame_budget bench_localize_frames)
  if(TARGET ${name})
    get_target_property(_excluded ${name} EXCLUDE_FROM_ALL)
    if(NOT _excluded)
      add_test(NAME ${name}_options_help COMMAND ${name} --help)
      set_tests_properties(${name}_options_help PROPERTIES PASS_REGULAR_EXPRESSION "Usage: ${name} ")
      add_test(NAME ${name}_options_unknown COMMAND ${name} --no-such-option 1)
      set_tests_properties(${name}_options_unknown PROPERTIES
                           PASS_REGULAR_EXPRESSION "${name}: unknown option --no-such-option")
      add_test(NAME ${name}_options_without_value COMMAND ${name} --seed)
      set_tests_properties(${name}_options_without_value PROPERTIES
                           PASS_REGULAR_EXPRESSION "${name}: option --seed needs a value")
    endif()
  endif()
endforeach()
