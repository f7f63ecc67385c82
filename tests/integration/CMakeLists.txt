# End-to-end tests of the service through the client library.
if(TARGET semmap_server_lib AND TARGET semmap_client AND TARGET semmap_synth)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPP_HTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
  semmap_add_test(service_integration_test
    SOURCES service_integration_test.cpp service_fixture.cpp service_data.cpp
    DEPS semmap_server_lib semmap_client semmap::synth semmap::forest PkgConfig::CPP_HTTPLIB_TEST
    LABELS integration)
  target_compile_definitions(service_integration_test PRIVATE
    SEMMAP_SERVER_EXECUTABLE="$<TARGET_FILE:semmap-server>")
  add_dependencies(service_integration_test semmap-server)
  semmap_add_test(durability_test
    SOURCES durability_test.cpp service_fixture.cpp service_data.cpp
    DEPS semmap_server_lib semmap_client semmap::synth semmap::forest semmap::persist
    LABELS integration)
  target_compile_definitions(durability_test PRIVATE
    SEMMAP_SERVER_EXECUTABLE="$<TARGET_FILE:semmap-server>")
  add_dependencies(durability_test semmap-server)
  semmap_add_test(security_integration_test
    SOURCES security_integration_test.cpp service_fixture.cpp service_data.cpp
    DEPS semmap_server_lib semmap_client semmap::synth semmap::forest PkgConfig::CPP_HTTPLIB_TEST
    LABELS integration)
  target_compile_definitions(security_integration_test PRIVATE
    SEMMAP_SERVER_EXECUTABLE="$<TARGET_FILE:semmap-server>")
  add_dependencies(security_integration_test semmap-server)
endif()
# The service core called directly, without gRPC (so it also runs under
# ThreadSanitizer: .ci/run).
if(TARGET semmap_server_core AND TARGET semmap_synth)
  semmap_add_test(service_core_test
    SOURCES service_core_test.cpp service_data.cpp
    DEPS semmap_server_core semmap::synth semmap::forest
    LABELS integration)
endif()
