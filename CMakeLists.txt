cmake_minimum_required(VERSION 3.25)
project(semmap VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the demo and the benchmarks are the main users of a
# plain `cmake -B build`; debugging builds ask for Debug explicitly.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(SEMMAP_WERROR "Treat warnings as errors on semmap targets (CI)" OFF)
option(SEMMAP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(SEMMAP_FUZZ "Link the fuzz targets with libFuzzer (clang only; tests/fuzz)" OFF)
option(SEMMAP_BUILD_TESTS "Build the test suite" ON)
option(SEMMAP_BUILD_BENCH "Build the benchmarks" ON)
option(SEMMAP_BUILD_SERVICE "Build proto, server and client (needs gRPC)" ON)

if(SEMMAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SEMMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SEMMAP_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Coverage instrumentation everywhere; only the fuzz targets link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(octomap REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(hwy REQUIRED)

include(cmake/SemmapHelpers.cmake)

add_subdirectory(common)
if(SEMMAP_BUILD_SERVICE)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()

if(SEMMAP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SEMMAP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
