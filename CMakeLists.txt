cmake_minimum_required(VERSION 3.25)
project(twinguard VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TWINGUARD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TWINGUARD_TESTS "Build the test suite" ON)
option(TWINGUARD_BENCHMARKS "Build the benchmarks in tests/bench" ON)
# libFuzzer targets in tests/fuzz (Clang only; scripts/fuzz.sh configures such a build).
option(TWINGUARD_FUZZ "Build the libFuzzer targets (Clang) with ASan and UBSan" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(PkgConfig REQUIRED)
# Double-precision Bullet: CMake's FindBullet would give the float build.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(TINYXML REQUIRED IMPORTED_TARGET tinyxml)
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
# The C++ build of Lua raises errors as C++ exceptions, so destructors run on lua_error.
pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4-c++)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# The command line (app/cli.cpp) and JSON in and out (engine/core/json.cpp).
find_package(CLI11 2.1 REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)

# Warnings as errors on our code only (targets below), never on third-party headers.
add_library(twinguard_warnings INTERFACE)
target_compile_options(twinguard_warnings INTERFACE -Wall -Wextra -Werror)
# GCC 12 reports -Wrestrict inside std::string concatenation at -O2 (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(twinguard_warnings INTERFACE -Wno-restrict)
endif()

add_library(twinguard_sanitize INTERFACE)
if(TWINGUARD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TWINGUARD_FUZZ needs Clang (CMAKE_CXX_COMPILER=clang++): libFuzzer is Clang's")
  endif()
  # Our code instrumented for coverage and checked by ASan and UBSan; the targets link libFuzzer.
  target_compile_options(twinguard_sanitize INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
  target_link_options(twinguard_sanitize INTERFACE -fsanitize=address,undefined)
elseif(TWINGUARD_SANITIZE)
  target_compile_options(twinguard_sanitize INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(twinguard_sanitize INTERFACE -fsanitize=address,undefined)
endif()

set(TWINGUARD_ROOT "${CMAKE_CURRENT_SOURCE_DIR}")

add_subdirectory(engine)
add_subdirectory(app)

if(TWINGUARD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TWINGUARD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
