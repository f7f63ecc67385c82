add_executable(semmap-server main.cpp)
target_link_libraries(semmap-server PRIVATE semmap::core)
semmap_warnings(semmap-server)
