# The cluster on loopback: real etcd, HAProxy and three semmap-server
# replicas (docs/operations.md "Replicas behind a proxy"). Each test starts
# its own cluster on free ports; they skip without the etcd or haproxy
# binaries (.ci/run installs them).
if(TARGET semmap_server_lib AND TARGET semmap_client AND TARGET semmap_synth)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPP_HTTPLIB_CLUSTER REQUIRED IMPORTED_TARGET cpp-httplib)
  semmap_add_test(cluster_test
    SOURCES cluster_test.cpp loadtest_failover_test.cpp cluster_fixture.cpp
    DEPS semmap_service_data semmap_server_lib semmap_client semmap::synth semmap::forest semmap::persist
         PkgConfig::CPP_HTTPLIB_CLUSTER
    LABELS integration cluster)
  target_compile_definitions(cluster_test PRIVATE
    SEMMAP_SERVER_EXECUTABLE="$<TARGET_FILE:semmap-server>"
    SEMMAP_CLI_EXECUTABLE="$<TARGET_FILE:semmap>")
  add_dependencies(cluster_test semmap-server semmap)
endif()
