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
  # Debian armhf baseline is ARMv7 + VFPv3-D16 (Raspberry Pi 2+ and every Cortex-A board).
  add_compile_options(-mfpu=vfpv3-d16)
  # GCC warns about the ABI change of passing aligned Eigen types on ARM; it is not a defect here.
  add_compile_options(-Wno-psabi)
endif()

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
