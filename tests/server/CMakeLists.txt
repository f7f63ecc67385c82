# Unit tests of the service's parts (no network); the conversions are tests/proto/.
# The server's state without protobuf or gRPC (also under ThreadSanitizer:
# .ci/run), and the gRPC status mapping.
if(TARGET semmap_server_state)
  semmap_add_test(server_state_test
    SOURCES server_options_test.cpp metrics_test.cpp worker_pool_test.cpp session_manager_test.cpp
    DEPS semmap_server_state)
endif()
if(TARGET semmap_server_lib)
  semmap_add_test(server_unit_test SOURCES grpc_status_test.cpp DEPS semmap_server_lib)
endif()
