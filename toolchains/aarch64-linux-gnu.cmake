# Cross toolchain for 64-bit ARM boards (Raspberry Pi 3/4/5 64-bit OS, Jetson) using Debian's
# multiarch cross compiler: no sysroot; the arm64 -dev packages live in /usr/lib/aarch64-linux-gnu.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(SIGNLOC_TRIPLET aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${SIGNLOC_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${SIGNLOC_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${SIGNLOC_TRIPLET})
set(PKG_CONFIG_EXECUTABLE /usr/bin/${SIGNLOC_TRIPLET}-pkg-config)
# Tests run under qemu-user. `-L /` on purpose: `-L /usr/aarch64-linux-gnu` mixes the cross libc6
# with the multiarch libc6:arm64 and threaded programs then hang.
set(CMAKE_CROSSCOMPILING_EMULATOR /usr/bin/qemu-aarch64-static -L /)
