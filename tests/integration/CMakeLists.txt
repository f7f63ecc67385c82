# End-to-end tests of the service through the client library.
if(TARGET semmap_server_lib AND TARGET semmap_client AND TARGET semmap_synth)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPP_HTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
  # A test of the real semmap-server, started from its test fixture.
  function(semmap_add_server_test name)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
    semmap_add_test(${name}
      SOURCES ${ARG_SOURCES} service_fixture.cpp service_data.cpp
      DEPS semmap_server_lib semmap_client semmap::synth semmap::forest ${ARG_DEPS}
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
    SOURCES service_core_test.cpp service_data.cpp
    DEPS semmap_server_core semmap::synth semmap::forest
    LABELS integration)
endif()
