# The service: semmap_server_lib (everything but main) and semmap-server.
# Only mapping_service.cpp, server.cpp and grpc_status.cpp include grpcpp
# (each such TU costs ~5 s to compile).
# Debian builds cpp-httplib as a compiled library (declarations in the
# header, definitions in libcpp-httplib.so); pkg-config has the flags.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_library(semmap_server_lib STATIC
  src/grpc_status.cpp
  src/server_options.cpp
  src/metrics.cpp
  src/worker_pool.cpp
  src/model_registry.cpp
  src/session_manager.cpp
  src/service_core.cpp
  src/mapping_service.cpp
  src/server.cpp)
add_library(semmap::server_lib ALIAS semmap_server_lib)
target_include_directories(semmap_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(semmap_server_lib
  PUBLIC semmap::core semmap::camera semmap::forest semmap::map semmap::mapper semmap::proto_convert semmap_proto
         gRPC::grpc++ spdlog::spdlog
  PRIVATE gRPC::grpc++_reflection PkgConfig::CPP_HTTPLIB)
semmap_warnings(semmap_server_lib)

add_executable(semmap-server main.cpp)
target_link_libraries(semmap-server PRIVATE semmap_server_lib)
semmap_warnings(semmap-server)
