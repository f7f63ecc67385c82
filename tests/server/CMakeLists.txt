# Unit tests of the service's parts (no network); the conversions are tests/proto/
if(TARGET semmap_server_lib)
  semmap_add_test(server_unit_test
    SOURCES grpc_status_test.cpp server_options_test.cpp metrics_test.cpp worker_pool_test.cpp
            session_manager_test.cpp
    DEPS semmap_server_lib semmap::proto_convert)
endif()
