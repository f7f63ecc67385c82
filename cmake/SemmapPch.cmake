# Precompiled headers (SEMMAP_PCH, default ON).
#
# Why: most of a clean build is parsing the same third-party headers again in
# every translation unit (grpcpp and the generated service headers ~8 s a TU,
# gtest+OpenCV+Eigen+spdlog ~5 s, OpenCV+Eigen+spdlog alone ~4 s on the CI
# machine). Each set is parsed once into a precompiled header and reused.
#
# How: a few donor targets each build one PCH of third-party (and generated)
# headers only, never our own headers, so editing semmap code never rebuilds a
# PCH. Consumers take the donor's PCH with REUSE_FROM. GCC accepts a PCH only
# when -fPIC/-fPIE and every macro the headers look at (NDEBUG, _REENTRANT
# from -pthread, the spdlog/fmt switches) match, so there is one donor per
# kind of target: libraries (-fPIC) and executables (-fPIE), without and with
# gRPC (-pthread). A mismatch is not an error (-Wno-error=invalid-pch): GCC
# then reads the headers as usual and the build is only slower; a clean build
# with no "invalid-pch" warning in its log is the check that every consumer
# really uses its donor's PCH.
#
# Not precompiled: semmap_core (it must not see Eigen or OpenCV), the
# Highway kernels (per-target pragmas and -ffp-contract=off), the fuzz
# targets and their seed maker (no gtest there: the tests' PCH would bring
# ::testing beside semmap::testing), the benchmarks and
# tests/map_registration, whose probes must compile semantic_octree.cpp
# exactly as a user's program would.
#
# A PCH hides a missing #include of a third-party header; -DSEMMAP_PCH=OFF
# builds without (CI's ASan tree does).
#
# ccache: a PCH build hits the cache only with CCACHE_SLOPPINESS
# pch_defines,time_macros (and include_file_mtime/ctime, since the PCH is
# always newer than the build started). When the launcher is ccache it is run
# through `cmake -E env` with that setting, so every dev build gets it.

set(SEMMAP_PCH_ENGINE_HEADERS
  <algorithm> <array> <atomic> <chrono> <cmath> <condition_variable> <cstdint> <cstring>
  <deque> <filesystem> <fstream> <functional> <map> <memory> <mutex> <optional> <sstream>
  <string> <string_view> <thread> <unordered_map> <utility> <variant> <vector>
  <Eigen/Core> <Eigen/Geometry> <opencv2/core.hpp> <fmt/format.h> <spdlog/spdlog.h>)
set(SEMMAP_PCH_TEST_HEADERS <gtest/gtest.h> <gmock/gmock.h>)
# The generated header is found on the include path ([[""]]: not a file here).
set(SEMMAP_PCH_GRPC_HEADERS <grpcpp/grpcpp.h> [["semmap/v1/mapping_service.grpc.pb.h"]])

if(SEMMAP_PCH AND CMAKE_CXX_COMPILER_LAUNCHER MATCHES "ccache")
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
      ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# semmap_pch_donor(name OBJECT|EXECUTABLE HEADERS ... DEPS ...): a target
# that only builds a PCH for others to reuse.
function(semmap_pch_donor name kind)
  if(NOT SEMMAP_PCH)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "HEADERS;DEPS" ${ARGN})
  set(stub ${CMAKE_CURRENT_BINARY_DIR}/${name}_stub.cpp)
  if(kind STREQUAL "EXECUTABLE")
    file(CONFIGURE OUTPUT ${stub} CONTENT "int main() { return 0; }\n")
    add_executable(${name} EXCLUDE_FROM_ALL ${stub})
  else()
    file(CONFIGURE OUTPUT ${stub} CONTENT "// PCH donor, see cmake/SemmapPch.cmake\n")
    add_library(${name} OBJECT EXCLUDE_FROM_ALL ${stub})
  endif()
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  semmap_warnings(${name})
  target_precompile_headers(${name} PRIVATE ${ARG_HEADERS})
endfunction()

# semmap_pch(target DONOR): the target reuses DONOR's PCH (nothing when
# SEMMAP_PCH is off or the donor was not made).
function(semmap_pch target donor)
  if(NOT SEMMAP_PCH OR NOT TARGET ${donor})
    return()
  endif()
  target_precompile_headers(${target} REUSE_FROM ${donor})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wno-error=invalid-pch)
  endif()
endfunction()
