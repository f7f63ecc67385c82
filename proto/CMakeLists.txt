# Generated protobuf/gRPC code (semmap_proto) and the one proto <-> engine
# conversion layer beside it (semmap_proto_convert). Nothing under common/
# links either.
set(SEMMAP_PROTO_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/semmap/v1/types.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/semmap/v1/mapping_service.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/semmap/v1/cluster.proto)
# The standard health service's messages, for the client's health stub
# (the server side uses libgrpc++'s built-in service; TOOLCHAIN.md pitfall 5).
set(SEMMAP_GRPC_PROTO_ROOT /usr/share/grpc-proto)
set(SEMMAP_HEALTH_PROTO ${SEMMAP_GRPC_PROTO_ROOT}/grpc/health/v1/health.proto)

add_library(semmap_proto STATIC)
add_library(semmap::proto ALIAS semmap_proto)
target_link_libraries(semmap_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(semmap_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

protobuf_generate(TARGET semmap_proto LANGUAGE cpp
  PROTOS ${SEMMAP_PROTO_FILES}
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET semmap_proto LANGUAGE grpc
  PROTOS ${SEMMAP_PROTO_FILES}
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>)
# protobuf_generate derives output names from the path relative to this
# source dir, which breaks for a proto outside the tree: run protoc directly.
set(SEMMAP_HEALTH_OUT ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1)
set(SEMMAP_HEALTH_GENERATED
  ${SEMMAP_HEALTH_OUT}/health.pb.cc ${SEMMAP_HEALTH_OUT}/health.pb.h
  ${SEMMAP_HEALTH_OUT}/health.grpc.pb.cc ${SEMMAP_HEALTH_OUT}/health.grpc.pb.h)
add_custom_command(
  OUTPUT ${SEMMAP_HEALTH_GENERATED}
  COMMAND protobuf::protoc
    --cpp_out=${CMAKE_CURRENT_BINARY_DIR}
    --grpc_out=${CMAKE_CURRENT_BINARY_DIR}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    -I ${SEMMAP_GRPC_PROTO_ROOT} ${SEMMAP_HEALTH_PROTO}
  DEPENDS ${SEMMAP_HEALTH_PROTO} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "Generating the gRPC health service stubs")
target_sources(semmap_proto PRIVATE ${SEMMAP_HEALTH_GENERATED})

# Sanitizer trees compile the generated messages and stubs without
# instrumentation: they are protoc's code over Debian's uninstrumented
# libprotobuf and gRPC, which no sanitizer sees either, and the fuzz targets
# aim at our conversions and validation, not at protoc's parser. Under clang
# 14 ASan+UBSan+coverage took 46 CPU-s for mapping_service.pb.cc alone and
# 14 s without (-O1 kept so fuzz_frame runs at speed); the proto library was
# a fifth of each sanitizer tree's build (.ci/run).
if(SEMMAP_SANITIZE OR SEMMAP_SANITIZE_THREAD OR SEMMAP_FUZZ)
  get_target_property(semmap_proto_sources semmap_proto SOURCES)
  list(FILTER semmap_proto_sources INCLUDE REGEX "\\.pb\\.cc$")
  set_property(SOURCE ${semmap_proto_sources} APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=all)
endif()

# The precompiled headers of everything that includes gRPC and the generated
# service (cmake/SemmapPch.cmake): libraries (-fPIC) and programs (-fPIE).
semmap_pch_donor(semmap_pch_grpc_lib OBJECT
  HEADERS ${SEMMAP_PCH_ENGINE_HEADERS} ${SEMMAP_PCH_GRPC_HEADERS}
  DEPS semmap_proto Eigen3::Eigen opencv_core spdlog::spdlog)
semmap_pch_donor(semmap_pch_grpc_exe EXECUTABLE
  HEADERS ${SEMMAP_PCH_ENGINE_HEADERS} ${SEMMAP_PCH_GRPC_HEADERS}
  DEPS semmap_proto Eigen3::Eigen opencv_core spdlog::spdlog)

# Conversions between the wire types and engine types, with validation.
add_library(semmap_proto_convert STATIC
  convert/internal.cpp
  convert/geometry.cpp
  convert/frames.cpp
  convert/labellings.cpp
  convert/maps.cpp
  convert/queries.cpp
  convert/status.cpp)
add_library(semmap::proto_convert ALIAS semmap_proto_convert)
target_include_directories(semmap_proto_convert PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_proto_convert PUBLIC semmap_proto semmap::camera semmap::map semmap::forest)
semmap_warnings(semmap_proto_convert)
semmap_pch(semmap_proto_convert semmap_pch_grpc_lib)

# The server's own records (sessions, models, metrics) on the wire: apart
# from the engine conversions so the client library does not link the
# server's state.
add_library(semmap_proto_convert_server STATIC convert/sessions.cpp convert/stats.cpp)
add_library(semmap::proto_convert_server ALIAS semmap_proto_convert_server)
target_link_libraries(semmap_proto_convert_server PUBLIC semmap_proto_convert semmap_server_state)
semmap_warnings(semmap_proto_convert_server)
semmap_pch(semmap_proto_convert_server semmap_pch_grpc_lib)
