# signloc::core — portable, heap-free algorithms. Depends on the C++ standard library and Eigen
# only; compiled without exceptions or RTTI. Sources are picked up per folder so each subsystem
# (geometry/, features/, detector/, filter/, ...) only adds files.
file(GLOB_RECURSE SIGNLOC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(signloc_core STATIC ${SIGNLOC_CORE_SOURCES})
add_library(signloc::core ALIAS signloc_core)
set_target_properties(signloc_core PROPERTIES OUTPUT_NAME signloc_core EXPORT_NAME core)
target_include_directories(signloc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Private headers shared by core's sources (e.g. target_clones.hpp); never installed.
target_include_directories(signloc_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_features(signloc_core PUBLIC cxx_std_17)
target_link_libraries(signloc_core PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:signloc_warnings>
                      $<BUILD_INTERFACE:signloc_realtime>)
signloc_record_stack_usage(signloc_core)
# Eigen must never allocate in core: fixed-size types only. Tests turn allocation into an assert.
target_compile_definitions(signloc_core PRIVATE EIGEN_RUNTIME_NO_MALLOC)

# The particle filter's per-particle loops must vectorise: sqrt without errno (no libm call
# branch) and no FP-trap assumptions (so selects may replace branches). IEEE results are
# unchanged: both flags only drop side effects core never observes (errno, FP exception flags).
set_source_files_properties(src/filter/particle_filter.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

configure_file(include/signloc/build_config.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/include/signloc/build_config.hpp @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/signloc/build_config.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/signloc)
# The SIFT inner loops take square roots of sums of squares (never negative): without errno
# handling and FP-trap semantics (nobody enables traps) they vectorise. Results are unchanged:
# both flags only drop errno/trap side effects, no rounding or reassociation.
set_source_files_properties(src/features/sift.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
# P3P and its polynomial solvers: without errno handling GCC emits sqrtsd inline; with it, the
# square roots on the solver's critical path became calls to libm's sqrt (with every xmm
# register spilled around them). Results are unchanged: no rounding or reassociation.
set_source_files_properties(src/geometry/p3p.cpp src/geometry/polynomial.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
