# The tests' forest and frames (service_data) and the fixture that starts a
# server (service_fixture): compiled once, not once per test binary that
# uses them (five and four binaries; about 90 CPU-s of a clean build).
# Position-dependent like the test executables, so that they share the
# tests' precompiled header (cmake/SemmapPch.cmake).
if(TARGET semmap_proto AND TARGET semmap_synth)
  add_library(semmap_service_data STATIC service_data.cpp)
  target_include_directories(semmap_service_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semmap_service_data
    PUBLIC semmap::synth semmap::forest semmap::testing GTest::gtest GTest::gmock)
  set_target_properties(semmap_service_data PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  semmap_warnings(semmap_service_data)
  semmap_test_optimization(semmap_service_data)
  semmap_pch(semmap_service_data semmap_pch_test)
endif()
# End-to-end tests of the service through the client library.
if(TARGET semmap_server_lib AND TARGET semmap_client AND TARGET semmap_synth)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPP_HTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
  add_library(semmap_service_fixture STATIC service_fixture.cpp)
  target_link_libraries(semmap_service_fixture
    PUBLIC semmap_service_data semmap_server_lib semmap_client)
  set_target_properties(semmap_service_fixture PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  semmap_warnings(semmap_service_fixture)
  semmap_test_optimization(semmap_service_fixture)
  semmap_pch(semmap_service_fixture semmap_pch_grpc_test)
  # A test of the real semmap-server, started from its test fixture.
  function(semmap_add_server_test name)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
    semmap_add_test(${name}
      SOURCES ${ARG_SOURCES}
      DEPS semmap_service_fixture semmap_server_lib semmap_client semmap::synth semmap::forest
           ${ARG_DEPS}
      LABELS integration)
    target_compile_definitions(${name} PRIVATE
      SEMMAP_SERVER_EXECUTABLE="$<TARGET_FILE:semmap-server>")
    add_dependencies(${name} semmap-server)
  endfunction()
  semmap_add_server_test(service_integration_test
    SOURCES service_integration_test.cpp calibrated_query_test.cpp DEPS PkgConfig::CPP_HTTPLIB_TEST)
  semmap_add_server_test(durability_test SOURCES durability_test.cpp DEPS semmap::persist)
  semmap_add_server_test(readiness_test
    SOURCES readiness_test.cpp DEPS PkgConfig::CPP_HTTPLIB_TEST semmap::persist)
  semmap_add_server_test(security_integration_test
    SOURCES security_integration_test.cpp DEPS PkgConfig::CPP_HTTPLIB_TEST)
endif()
# The service core called directly, without gRPC (so it also runs under
# ThreadSanitizer: .ci/run).
if(TARGET semmap_server_core AND TARGET semmap_synth)
  semmap_add_test(service_core_test
    SOURCES service_core_test.cpp
    DEPS semmap_service_data semmap_server_core semmap::synth semmap::forest
    LABELS integration)
endif()
