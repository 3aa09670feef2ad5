cmake_minimum_required(VERSION 3.25)
project(retex VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "OpenCL-portable toolkit for texture transfer, synthesis and retexturing")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RETEX_BUILD_TESTS "Build the Catch2 test suite" ON)
option(RETEX_BUILD_BENCH "Build retex-bench" ON)
option(RETEX_WERROR "Treat warnings as errors" OFF)
# Sanitizers for the whole build, e.g. -DRETEX_SANITIZE=address,undefined (docs/testing.md).
set(RETEX_SANITIZE "" CACHE STRING "Comma list of -fsanitize= checks for every target (empty: none)")
if(RETEX_SANITIZE)
  add_compile_options(-fsanitize=${RETEX_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${RETEX_SANITIZE})
endif()
option(RETEX_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; sanitizers on everything)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(RetexDependencies)
include(RetexWarnings)
include(EmbedResources)

# Every .cl/.clh under kernels/ is embedded into lib/cl at build time.
set(RETEX_KERNEL_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/kernels)
set(RETEX_SAMPLE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/apps/retex/sample)

if(RETEX_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "retex: RETEX_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++; Debian: clang libclang-rt-14-dev)")
  endif()
  # Every target (libraries included) gets coverage instrumentation and ASan+UBSan; UB aborts.
  # The fuzz executables add -fsanitize=fuzzer at link (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(lib)
add_subdirectory(apps/retex)

if(RETEX_BUILD_TESTS)
  enable_testing()
  include(RetexTesting)
  add_subdirectory(tests)
endif()
if(RETEX_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(RETEX_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
