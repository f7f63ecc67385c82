# The service in three layers:
#   semmap_server_state  options, metrics, workers, models, sessions (no
#                        protobuf, no gRPC; the records proto/convert/ encodes)
#   semmap_server_core   the services on protobuf messages (service_core and
#                        *_service.cpp), no gRPC
#   semmap_server_lib    the gRPC layer: mapping_service.cpp, one reactor per
#                        streaming RPC, server.cpp
#   semmap-server        main
# Only the gRPC layer includes grpcpp (each such TU costs ~5 s to compile).
# Debian builds cpp-httplib as a compiled library (declarations in the
# header, definitions in libcpp-httplib.so); pkg-config has the flags.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# OpenSSL (libssl-dev) for the metrics endpoint's certificate reloading.
find_package(OpenSSL REQUIRED)
# etcd's HTTP/JSON gateway speaks JSON (nlohmann-json3-dev).
find_package(nlohmann_json 3 REQUIRED)

# semmap_server_library(name PCH donor SOURCES ... PUBLIC ... PRIVATE ...):
# the static library semmap_<name> (alias semmap::<name>) of sources in
# src/, with the public headers in include/ and src/ private.
function(semmap_server_library name)
  cmake_parse_arguments(ARG "" "PCH" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(semmap_${name} STATIC ${ARG_SOURCES})
  add_library(semmap::${name} ALIAS semmap_${name})
  target_include_directories(semmap_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(semmap_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  semmap_warnings(semmap_${name})
  semmap_pch(semmap_${name} ${ARG_PCH})
endfunction()

semmap_server_library(server_state PCH semmap_pch_lib
  SOURCES src/server_options.cpp src/server_args.cpp src/metrics.cpp src/worker_pool.cpp
          src/model_registry.cpp src/session.cpp src/session_manager.cpp src/auth.cpp
          src/tenant_limits.cpp
  PUBLIC semmap::core semmap::camera semmap::forest semmap::map semmap::mapper semmap::persist
         spdlog::spdlog
  PRIVATE OpenSSL::Crypto semmap_args)

# The services on protobuf messages, without gRPC: what service_core_test
# (also under ThreadSanitizer, which Debian's gRPC defeats) exercises.
semmap_server_library(server_core PCH semmap_pch_grpc_lib
  SOURCES src/service_context.cpp src/session_durability.cpp src/session_restore.cpp
          src/session_service.cpp src/frame_service.cpp src/query_service.cpp src/service_core.cpp src/etcd_client.cpp
          src/session_ownership.cpp
  PUBLIC semmap_server_state semmap::proto_convert semmap::proto_convert_server semmap_proto
         spdlog::spdlog
  PRIVATE PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json)

# The gRPC layer: the service, one reactor per streaming RPC, the server.
semmap_server_library(server_lib PCH semmap_pch_grpc_lib
  SOURCES src/grpc_status.cpp src/mapping_service.cpp src/frame_stream_reactor.cpp
          src/label_batch_reactor.cpp src/export_map_reactor.cpp src/import_map_reactor.cpp
          src/server.cpp src/tls.cpp
  PUBLIC semmap_server_core semmap_server_state semmap::proto_convert
         semmap::proto_convert_server semmap_proto gRPC::grpc++ spdlog::spdlog
  PRIVATE gRPC::grpc++_reflection PkgConfig::CPP_HTTPLIB OpenSSL::SSL OpenSSL::Crypto)

add_executable(semmap-server main.cpp)
target_link_libraries(semmap-server PRIVATE semmap_server_lib)
semmap_warnings(semmap-server)
semmap_pch(semmap-server semmap_pch_grpc_exe)
