cmake_minimum_required(VERSION 3.25)
project(imufuse VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(IMUFUSE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(IMUFUSE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# The portable cores alone (per-sample fusion; the sensor-array engine, MPU driver and
# registers): what the LPC1768 firmware links. With
# -DCMAKE_TOOLCHAIN_FILE=drivers/lpc1768/cmake/arm-none-eabi.cmake they are built for the
# Cortex-M3 (tests/run-all.sh does both).
option(IMUFUSE_PORTABLE_ONLY "Build only the portable cores" OFF)
set(IMUFUSE_SANITIZE "" CACHE STRING "Sanitizer build: empty, 'address' (ASan+UBSan) or 'thread'")
option(IMUFUSE_FUZZ "Build the libFuzzer targets (clang; tests/fuzz/run-fuzzers.sh)" OFF)
# Off for users: a newer compiler's new warning must not break their build. tests/run-all.sh
# (and so CI) turns it on.
option(IMUFUSE_WERROR "Make compiler warnings on imufuse's own code errors" OFF)

# Warnings (and, with IMUFUSE_WERROR, errors) on our own code only; third-party headers
# come in as SYSTEM.
function(imufuse_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(IMUFUSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
    # GCC 12 at -O3 raises false -Wrestrict warnings inside std::string's
    # operator+ (GCC bug 105329, fixed in 13): shown, but not errors there.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      target_compile_options(${target} PRIVATE -Wno-error=restrict)
    endif()
  endif()
endfunction()

if(IMUFUSE_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
elseif(IMUFUSE_SANITIZE STREQUAL "thread")
  # -Wno-tsan: GCC warns that TSan does not model the fences Asio's headers use;
  # our Asio handlers all run on the one I/O thread, so those fences order nothing.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  add_link_options(-fsanitize=thread)
elseif(IMUFUSE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "IMUFUSE_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
elseif(NOT IMUFUSE_SANITIZE STREQUAL "")
  message(FATAL_ERROR "IMUFUSE_SANITIZE must be empty, 'address' or 'thread'")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(fusion)
add_subdirectory(drivers)
if(IMUFUSE_PORTABLE_ONLY)
  return()
endif()

# CMake 3.30 and later (Debian 13) find Boost through its own BoostConfig.cmake.
if(POLICY CMP0167)
  cmake_policy(SET CMP0167 NEW)
endif()
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(PkgConfig REQUIRED)
# The plot of `imufuse allan --plot`: FreeType for the PNG text, libpng to write it (no X11).
pkg_check_modules(FREETYPE REQUIRED IMPORTED_TARGET freetype2)
pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)

add_subdirectory(daemon)
include(packaging/install.cmake)

if(IMUFUSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
