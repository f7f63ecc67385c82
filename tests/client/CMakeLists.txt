# The client side: the `semmap` remote commands against a real server, the
# Python example client, and the Docker files.
if(NOT TARGET semmap_client OR NOT TARGET semmap_server_lib)
  return()
endif()

semmap_add_test(arg_parser_test SOURCES arg_parser_test.cpp DEPS semmap::args)

semmap_add_test(cli_remote_test
  SOURCES cli_remote_test.cpp
  DEPS semmap_server_lib semmap_client semmap::args semmap::forest semmap::synth)
target_include_directories(cli_remote_test PRIVATE ${PROJECT_SOURCE_DIR}/client)
target_compile_definitions(cli_remote_test PRIVATE SEMMAP_CLI_PATH="$<TARGET_FILE:semmap>"
  SEMMAP_STOCK_OCTOMAP_READER="$<TARGET_FILE:map_export_read_stock>")
add_dependencies(cli_remote_test semmap map_export_read_stock)

# The Dockerfile must run the README's install script and copy binaries the
# build really produces (no Docker engine runs here, so this is checked
# against the build tree); runtime-packages.sh runs on the real binaries.
semmap_add_test(docker_files_test
  SOURCES docker_files_test.cpp
  DEPS semmap::core)
target_compile_definitions(docker_files_test PRIVATE
  SEMMAP_SERVER_BINARY="$<TARGET_FILE:semmap-server>"
  SEMMAP_CLI_BINARY="$<TARGET_FILE:semmap>")
add_dependencies(docker_files_test semmap semmap-server)

# The Python example client against a real semmap-server. Skips (77) when
# /usr/bin/python3 cannot import grpc and grpc_tools.
add_test(NAME client.python_example
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_example_test.py
          --semmap $<TARGET_FILE:semmap> --server $<TARGET_FILE:semmap-server>
          --example ${PROJECT_SOURCE_DIR}/client/python/where_is_the_mug.py
          --proto-dir ${PROJECT_SOURCE_DIR}/proto
          --work-dir ${CMAKE_CURRENT_BINARY_DIR}/python_example)
set_tests_properties(client.python_example PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS client)
# The same over TLS with a bearer token (SEMMAP_TOKEN), and refused without it.
add_test(NAME client.python_example_tls_token
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_example_test.py
          --semmap $<TARGET_FILE:semmap> --server $<TARGET_FILE:semmap-server>
          --example ${PROJECT_SOURCE_DIR}/client/python/where_is_the_mug.py
          --proto-dir ${PROJECT_SOURCE_DIR}/proto
          --work-dir ${CMAKE_CURRENT_BINARY_DIR}/python_example_tls
          --certs-script ${PROJECT_SOURCE_DIR}/tests/testing/make_test_certs.sh)
set_tests_properties(client.python_example_tls_token PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
  LABELS client)

# The annotation window under Xvfb with real X events (xdotool).
if(TARGET semmap-annotate-gui)
  semmap_add_test(annotate_gui_test
    SOURCES annotate_gui_test.cpp
    DEPS semmap::annotate semmap::synth)
  target_compile_definitions(annotate_gui_test PRIVATE
    SEMMAP_CLI="$<TARGET_FILE:semmap>"
    SEMMAP_ANNOTATE_GUI="$<TARGET_FILE:semmap-annotate-gui>"
    SEMMAP_SCREENSHOT="${CMAKE_CURRENT_BINARY_DIR}/annotate_gui_screenshot.png")
  add_dependencies(annotate_gui_test semmap semmap-annotate-gui)
endif()
