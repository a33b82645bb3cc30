cmake_minimum_required(VERSION 3.22)
project(agglo VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AGGLO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AGGLO_BUILD_TESTS "Build the test suite" ON)
option(AGGLO_BUILD_BENCH "Build the benchmarks" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Portable optimisation: x86-64-v2 runs on any x86 machine of the last decade. AGGLO_MARCH may
# name another level (x86-64-v3, native) for a machine of one's own.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(AGGLO_MARCH "x86-64-v2" CACHE STRING "-march level on x86-64")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=${AGGLO_MARCH})
endif()
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

if(AGGLO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(CLI11 CONFIG QUIET)
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_subdirectory(engine)
add_subdirectory(fragments)
add_subdirectory(render)
add_subdirectory(validation)
add_subdirectory(app)

if(AGGLO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(AGGLO_BUILD_BENCH)
  add_subdirectory(bench)
endif()
