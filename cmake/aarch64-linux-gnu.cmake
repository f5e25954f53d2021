# CMake toolchain: hexforce for an arm64 (aarch64) robot computer, built on
# an amd64 Debian 12 with Debian's cross toolchain (crossbuild-essential-arm64)
# against the arm64 -dev packages unpacked into a sysroot (scripts/arm64
# makes it: liblcm-dev has no Multi-Arch, so the arm64 libraries cannot be
# installed beside the amd64 ones), and run under qemu-user.
#
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake \
#         -DHEXFORCE_SYSROOT=DIR -DHEXFORCE_HOST_MAN_DIR=HOST_BUILD/man
#
# The C library and the compiler's own are the cross toolchain's
# (/usr/aarch64-linux-gnu); the sysroot adds the libraries' headers, their
# .so and pkg-config files. Tests run through qemu-aarch64-static with the
# sysroot as its prefix (CMAKE_CROSSCOMPILING_EMULATOR: ctest uses it).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(HEXFORCE_DEB_ARCH arm64 CACHE STRING "Debian architecture of the packages")
set(triple aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${triple}-gcc)
set(CMAKE_CXX_COMPILER ${triple}-g++)

# (try_compile's projects read this file too, and see only what is listed)
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES HEXFORCE_SYSROOT)
if(NOT HEXFORCE_SYSROOT)
  message(FATAL_ERROR "HEXFORCE_SYSROOT: the arm64 -dev packages unpacked (scripts/arm64 makes it)")
endif()
set(HEXFORCE_SYSROOT ${HEXFORCE_SYSROOT} CACHE PATH "arm64 libraries, unpacked")
set(CMAKE_FIND_ROOT_PATH ${HEXFORCE_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # lcm-gen, help2man, python: the host's
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)    # Eigen's CMake package: headers only, the host's

set(libdirs ${HEXFORCE_SYSROOT}/usr/lib/${triple} ${HEXFORCE_SYSROOT}/lib/${triple})
set(flags "-isystem ${HEXFORCE_SYSROOT}/usr/include -isystem ${HEXFORCE_SYSROOT}/usr/include/${triple}")
set(CMAKE_C_FLAGS_INIT "${flags}")
set(CMAKE_CXX_FLAGS_INIT "${flags}")
set(link "")
foreach(d ${libdirs})
  string(APPEND link " -L${d} -Wl,-rpath-link,${d}")
endforeach()
set(CMAKE_EXE_LINKER_FLAGS_INIT "${link}")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "${link}")

# pkg-config: the sysroot's .pc files only, their paths inside it
set(ENV{PKG_CONFIG_LIBDIR} "${HEXFORCE_SYSROOT}/usr/lib/${triple}/pkgconfig:${HEXFORCE_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${HEXFORCE_SYSROOT}")
set(ENV{PKG_CONFIG_PATH} "")

find_program(QEMU_AARCH64 qemu-aarch64-static REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR ${QEMU_AARCH64} -L ${HEXFORCE_SYSROOT})
