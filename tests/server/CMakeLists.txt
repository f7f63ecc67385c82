# Unit tests of the service's parts (no network) and of the proto conversions.
if(TARGET semmap_server_lib)
  semmap_add_test(server_unit_test
    SOURCES grpc_status_test.cpp server_options_test.cpp metrics_test.cpp worker_pool_test.cpp
            session_manager_test.cpp convert_test.cpp
    DEPS semmap_server_lib semmap::proto_convert)
endif()
