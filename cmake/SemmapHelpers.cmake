# Warnings go on our own targets only; third-party headers come in through
# imported targets as -isystem and stay quiet.
function(semmap_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(SEMMAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# semmap_add_library(name [STATIC|SHARED|OBJECT] SOURCES ... DEPS ... PRIVATE_DEPS ...)
# Creates semmap_<name> with alias semmap::<name>; public headers live in
# common/include.
function(semmap_add_library name)
  cmake_parse_arguments(ARG "STATIC;SHARED;OBJECT" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(kind STATIC)
  if(ARG_SHARED)
    set(kind SHARED)
  elseif(ARG_OBJECT)
    set(kind OBJECT)
  endif()
  add_library(semmap_${name} ${kind} ${ARG_SOURCES})
  add_library(semmap::${name} ALIAS semmap_${name})
  target_include_directories(semmap_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/common/include>)
  target_link_libraries(semmap_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  semmap_warnings(semmap_${name})
  # core stays without: it must not see Eigen or OpenCV (SemmapPch.cmake).
  if(NOT name STREQUAL "core")
    semmap_pch(semmap_${name} semmap_pch_lib)
  endif()
endfunction()

# semmap_test_optimization(target): a test's own code is compiled at -O1 in
# Release builds, the libraries it tests at -O3 as users get them. Code
# generation was three quarters of a test TU's compile time at -O3 (gcc 12
# -ftime-report on semantic_map_test.cpp), for test bodies that run once;
# -O1 keeps the inlined engine templates and Eigen in the tests fast enough.
# The tests' PCH donors get the same flag (a PCH is valid only for the -O
# level it was built with).
function(semmap_test_optimization target)
  target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:-O1>)
endfunction()

# semmap_add_test(name SOURCES ... DEPS ...): one gtest binary per unit,
# each test case discovered as its own ctest entry (its own process, so
# servers on port 0 never clash).
function(semmap_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} semmap::testing GTest::gtest GTest::gmock GTest::gtest_main)
  semmap_warnings(${name})
  semmap_test_optimization(${name})
  # A test that links the service links gRPC, hence -pthread: its own donor.
  if(ARG_DEPS MATCHES "server_lib|server_core|client|proto")
    semmap_pch(${name} semmap_pch_grpc_test)
  else()
    semmap_pch(${name} semmap_pch_test)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()
