cmake_minimum_required(VERSION 3.25)
# Release code with line tables only (-g1: backtraces, perf and sanitizers
# name functions and lines). Full debug info costs a third more compile
# time on every file; -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG"
# brings it back. A build directory configured before this default keeps
# its cached flags (-g) until given this one.
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "flags of RelWithDebInfo builds")
project(agnav VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

# Unity builds: each target's sources compile as one translation unit, so
# the headers they share (nlohmann/json, Eigen, spdlog, CLI11, GoogleTest)
# are parsed, and their templates instantiated and optimised, once per
# target rather than once per file: a fresh build costs a third of the CPU
# time (tools/build_times.sh). So a name in an anonymous namespace must be
# unique within its target: two definitions alike fail to compile, but two
# functions of one name and different parameters become overloads silently,
# and a file may lean on an include another file of its unit made (an
# -DAGNAV_UNITY=OFF build finds those).
# -DAGNAV_UNITY=OFF compiles file by file (quicker to rebuild after editing
# one file of a large target; what clang-tidy and include checks want), and
# -DCMAKE_UNITY_BUILD_BATCH_SIZE=N puts N sources in each unit instead.
option(AGNAV_UNITY "Compile each target's sources as one unit (unity build)" ON)
set(CMAKE_UNITY_BUILD ${AGNAV_UNITY})
set(CMAKE_UNITY_BUILD_BATCH_SIZE 0 CACHE STRING "sources per unity unit (0: the whole target)")

# Warnings live in one INTERFACE target that every agnav target links.
add_library(agnav_warnings INTERFACE)
target_compile_options(agnav_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)

# Third-party packages: all from Debian 12 (see container/install-deps.sh).
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(assimp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

# The Python module links the static libraries into a shared object, so
# they are position-independent. Always: turning the module on later
# (container/build.sh after build.sh --demo) then rebuilds nothing.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
option(AGNAV_PYTHON "Build the Python module (import agnav)" ON)
if(AGNAV_PYTHON)
  # Debian's interpreter, the one python3-numpy and pybind11-dev are for (a
  # pyenv or conda python3 first on PATH has neither).
  if(EXISTS /usr/bin/python3 AND NOT DEFINED Python_EXECUTABLE)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(AGNAV_PYTHON_INTERPRETER "${Python_EXECUTABLE}")
  if(NOT AGNAV_PYTHON_INTERPRETER)
    set(AGNAV_PYTHON_INTERPRETER python3)
  endif()
endif()

# Writes `content` to `path` only when it differs: the built-in text files
# (prompts, episode sets, the paper's numbers) are written at each
# configure, and an unchanged one must not recompile what includes it
# (container/build.sh after build.sh --demo configures again).
function(agnav_write_if_changed path content)
  if(EXISTS "${path}")
    file(READ "${path}" old)
    if("${old}" STREQUAL "${content}")
      return()
    endif()
  endif()
  file(WRITE "${path}" "${content}")
endfunction()

# `agnav bench` and bench/: container/build.sh --demo leaves them out (the
# demo needs neither), and its binary's `agnav bench` says how to build them.
option(AGNAV_BENCH "Build the benchmarks (agnav bench)" ON)

add_subdirectory(base)
add_subdirectory(store)
add_subdirectory(nav)
add_subdirectory(render)
add_subdirectory(ingest)
add_subdirectory(sim)
add_subdirectory(report)
add_subdirectory(vlm)
add_subdirectory(agent)
add_subdirectory(jobs)
add_subdirectory(review)
if(AGNAV_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(cli)
if(AGNAV_PYTHON)
  add_subdirectory(python)
endif()

option(AGNAV_BUILD_TESTS "Build the GoogleTest suite" ON)
if(AGNAV_BUILD_TESTS AND NOT AGNAV_BENCH)
  message(FATAL_ERROR "the tests run agnav bench: -DAGNAV_BUILD_TESTS=ON needs -DAGNAV_BENCH=ON")
endif()
if(AGNAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
