# ArgParser: the command lines of `semmap`, `semmap-annotate-gui` and
# `semmap-server` (the engine has none; it uses semmap/core/strings.h).
add_library(semmap_args STATIC args/arg_parser.cpp)
add_library(semmap::args ALIAS semmap_args)
target_include_directories(semmap_args PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/args/include)
target_link_libraries(semmap_args PUBLIC semmap::core)
semmap_warnings(semmap_args)
semmap_pch(semmap_args semmap_pch_lib)

# The C++ client library (robot processes, the CLI, the service tests).
add_library(semmap_client STATIC lib/mapping_client.cpp)
add_library(semmap::client ALIAS semmap_client)
target_include_directories(semmap_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap_client PUBLIC semmap::camera semmap::proto_convert semmap_proto gRPC::grpc++)
semmap_warnings(semmap_client)
semmap_pch(semmap_client semmap_pch_grpc_lib)

# The `semmap` command-line tool. Subcommands are cmd_*.cpp files that
# register themselves; they are compiled into the executable directly so the
# registrations survive linking.
file(GLOB SEMMAP_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/cmd_*.cpp)
add_executable(semmap cli/main.cpp ${SEMMAP_CLI_COMMANDS})
# Model inspection (forest module) for `semmap inspect MODEL`.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/inspect_model.cpp)
  target_sources(semmap PRIVATE cli/inspect_model.cpp)
endif()
target_include_directories(semmap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(semmap PRIVATE semmap::core semmap::args semmap::camera semmap::datasets)
foreach(lib IN ITEMS semmap_synth semmap_forest semmap_eval semmap_map semmap_mapper
                     semmap_annotate)
  if(TARGET ${lib})
    target_link_libraries(semmap PRIVATE ${lib})
  endif()
endforeach()
if(TARGET semmap_client)
  target_link_libraries(semmap PRIVATE semmap_client)
endif()
semmap_warnings(semmap)
if(TARGET semmap_client)
  semmap_pch(semmap semmap_pch_grpc_exe)
elseif(SEMMAP_PCH)
  target_precompile_headers(semmap PRIVATE ${SEMMAP_PCH_ENGINE_HEADERS})
endif()

# The interactive annotation window: the one program that links OpenCV
# HighGUI (Qt5). Kept out of `semmap` so the CLI, the server and the
# runtime image (docker/) never load Qt; `semmap annotate --interactive`
# starts it from beside itself.
find_package(OpenCV QUIET COMPONENTS highgui)
if(OpenCV_highgui_FOUND OR TARGET opencv_highgui)
  add_executable(semmap-annotate-gui annotate/annotate_gui.cpp)
  target_include_directories(semmap-annotate-gui PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(semmap-annotate-gui PRIVATE semmap_annotate semmap::core semmap::args
                                                    opencv_highgui)
  semmap_warnings(semmap-annotate-gui)
endif()
