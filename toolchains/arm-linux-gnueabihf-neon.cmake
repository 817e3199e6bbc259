# 32-bit ARM hard-float with NEON: ARMv7-A + NEON-VFPv4 (Cortex-A7, and Cortex-A53 / A72 running
# a 32-bit OS such as Raspberry Pi OS 32-bit), the same Debian cross compiler and libraries as
# arm-linux-gnueabihf.cmake (whose default, Debian's armhf baseline, is VFPv3-D16 without NEON).
# The FPU is SIGNLOC_ARM_FPU=neon-vfpv4 (the preset's cache variable; cmake/SignlocFlags.cmake
# passes -mfpu). Same bits as the other targets: -ffp-contract=off keeps VFPv4's fused
# multiply-add out, and GCC vectorises float code for ARMv7 NEON only under
# -funsafe-math-optimizations (NEON flushes denormals), which the build never sets.
include(${CMAKE_CURRENT_LIST_DIR}/arm-linux-gnueabihf.cmake)
set(CMAKE_C_FLAGS_INIT "-march=armv7-a -mfpu=neon-vfpv4 -mfloat-abi=hard -mtune=cortex-a7")
set(CMAKE_CXX_FLAGS_INIT "-march=armv7-a -mfpu=neon-vfpv4 -mfloat-abi=hard -mtune=cortex-a7")
