# Benchmarks print figures; they never fail on a slow machine. Run: build/<preset>/benchmarks/...
find_package(benchmark REQUIRED)
file(GLOB SIGNLOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS SIGNLOC_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE signloc_platform signloc_core benchmark::benchmark signloc_warnings)
endforeach()
# Detector evaluation renders its own held-out scenes: needs the simulator.
foreach(name IN ITEMS bench_detector)
  if(TARGET ${name})
    target_link_libraries(${name} PRIVATE signloc_sim)
  endif()
endforeach()

# bench_sift compares against OpenCV's SIFT when OpenCV is installed (host builds only).
if(TARGET bench_sift AND SIGNLOC_WITH_OPENCV_BENCH AND NOT CMAKE_CROSSCOMPILING)
  find_package(OpenCV QUIET COMPONENTS core imgproc features2d)
  if(OpenCV_FOUND)
    target_link_libraries(bench_sift PRIVATE ${OpenCV_LIBS})
    target_compile_definitions(bench_sift PRIVATE SIGNLOC_HAVE_OPENCV=1)
    message(STATUS "bench_sift: comparing against OpenCV ${OpenCV_VERSION}")
  endif()
endif()
