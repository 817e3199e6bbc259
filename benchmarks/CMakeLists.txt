# Benchmarks print figures; they never fail on a slow machine. Run: build/<preset>/benchmarks/...
find_package(benchmark REQUIRED)
file(GLOB SIGNLOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS SIGNLOC_BENCH_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE signloc_platform signloc_core benchmark::benchmark signloc_warnings)
endforeach()
# Detector evaluation renders its own held-out scenes: needs the simulator.
foreach(name IN ITEMS bench_detector bench_oracle_tmp)
  if(TARGET ${name})
    target_link_libraries(${name} PRIVATE signloc_sim)
  endif()
endforeach()
