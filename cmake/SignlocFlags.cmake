# Compiler flags shared by all project code.
#
# signloc_warnings: warnings as errors for every project target (not for consumers).
# signloc_realtime: the real-time rules of core: no exceptions, no RTTI.
add_library(signloc_warnings INTERFACE)
target_compile_options(signloc_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wdouble-promotion -Werror)

add_library(signloc_realtime INTERFACE)
target_compile_options(signloc_realtime INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti>)

# Bit-identical floating point on x86-64, aarch64 and armhf: never contract a*b+c into an FMA
# (aarch64 GCC would otherwise do so and the seeded filter would diverge across boards).
add_compile_options(-ffp-contract=off)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(armv7|arm$)")
  # Debian armhf baseline is ARMv7 + VFPv3-D16 (Raspberry Pi 2+ and every Cortex-A board);
  # armhf-neon-release sets neon-vfpv4 (Cortex-A7 / A53 / A72 in 32-bit mode).
  set(SIGNLOC_ARM_FPU "vfpv3-d16" CACHE STRING "ARMv7 -mfpu: vfpv3-d16 (armhf baseline) or neon-vfpv4")
  add_compile_options(-mfpu=${SIGNLOC_ARM_FPU})
  # GCC warns about the ABI change of passing aligned Eigen types on ARM; it is not a defect here.
  add_compile_options(-Wno-psabi)
endif()

# signloc_stack_usage: GCC writes each function's frame size (.su) and the call graph with those
# sizes (.ci, VCG) next to every object of the code that runs on the robot's threads (core,
# platform, the localizer); scripts/stack-budget turns them into the worst stack depth of each
# thread entry and the `stack_budget` test checks it. The flags change no generated code. Off
# under the sanitizers (their frames are not the deployed ones) and for compilers other than GCC.
add_library(signloc_stack_usage INTERFACE)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 10
   AND NOT SIGNLOC_SANITIZE)
  set(_signloc_stack_usage_default ON)
else()
  set(_signloc_stack_usage_default OFF)
endif()
option(SIGNLOC_STACK_USAGE "Record frame sizes and call graphs for the stack_budget test (GCC >= 10)"
       ${_signloc_stack_usage_default})
if(SIGNLOC_STACK_USAGE)
  target_compile_options(signloc_stack_usage INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fstack-usage -fcallgraph-info=su>)
endif()
# signloc_record_stack_usage(target): compile `target` with the flags above. ccache restores the
# .su file of a cached object but not the .ci call graph, so such targets bypass a ccache
# launcher (the rest of the build keeps it).
function(signloc_record_stack_usage target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:signloc_stack_usage>)
  get_target_property(_launcher ${target} CXX_COMPILER_LAUNCHER)
  if(SIGNLOC_STACK_USAGE AND _launcher MATCHES "ccache")
    set_target_properties(${target} PROPERTIES CXX_COMPILER_LAUNCHER "")
  endif()
endfunction()

if(SIGNLOC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SIGNLOC_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
# Fuzzing (tests/fuzz): coverage instrumentation for libFuzzer in every project object, with
# ASan + UBSan so that a bad read, a leak or undefined behaviour is a finding, not luck.
if(SIGNLOC_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# signloc_unity_build(target): compile `target` as unity batches of 8 files when
# SIGNLOC_UNITY_BUILD is on (see the option in the top-level CMakeLists.txt). Files marked
# SKIP_UNITY_BUILD_INCLUSION (own macros before system headers) are compiled alone.
function(signloc_unity_build target)
  if(SIGNLOC_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  endif()
endfunction()
