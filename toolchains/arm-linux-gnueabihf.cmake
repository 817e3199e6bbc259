# Cross toolchain for 32-bit ARM hard-float boards (Raspberry Pi OS 32-bit, ARMv7 + VFPv3/NEON)
# using Debian's multiarch cross compiler: no sysroot; armhf -dev packages live in
# /usr/lib/arm-linux-gnueabihf.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR armv7l)
set(SIGNLOC_TRIPLET arm-linux-gnueabihf)
set(CMAKE_C_COMPILER ${SIGNLOC_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${SIGNLOC_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${SIGNLOC_TRIPLET})
set(PKG_CONFIG_EXECUTABLE /usr/bin/${SIGNLOC_TRIPLET}-pkg-config)
# `-L /` on purpose: `-L /usr/arm-linux-gnueabihf` mixes two glibc builds and threaded programs crash.
set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-arm-static -L /)
