# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(Bricktree VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BT_TSAN "Build with ThreadSanitizer (the loaders, streamer, live build and MPI tests)" OFF)
option(BT_FUZZ "Build only the libFuzzer targets of tests/fuzz (clang)" OFF)
option(BT_WERROR "Treat warnings as errors" OFF)
option(BT_BUILD_TESTS "Build the test suite" ON)

# Contraction off: the reference renderer and the tests rely on deterministic float results.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(BT_WERROR)
  add_compile_options(-Werror)
endif()
if(BT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(BT_TSAN)
  # core/parallel.h: the loops on std::threads, which TSan sees (Debian's oneTBB is not instrumented).
  add_compile_definitions(BT_STD_THREADS)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(glm REQUIRED)
find_package(Vulkan REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
# Debian 12's OpenImageIOConfig.cmake names /usr/include/opencv4, which only libopencv-dev
# provides; its pkg-config file has no such problem.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
# Debian's serial HDF5 (C API); its pkg-config file is the one that names the serial flavour.
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)

if(BT_FUZZ)
  # The readers and what they need, instrumented for libFuzzer with ASan and UBSan; nothing else.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(core)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(core)
add_subdirectory(cpu_reference)
add_subdirectory(host)
add_subdirectory(tools)
if(BT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
