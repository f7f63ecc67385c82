execute_process(COMMAND git rev-parse --short HEAD
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE SEMMAP_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT SEMMAP_GIT_REVISION)
  set(SEMMAP_GIT_REVISION unknown)
endif()

semmap_add_library(core
  SOURCES status.cpp check.cpp strings.cpp version.cpp class_table.cpp file_system.cpp byte_io.cpp json.cpp
          progress.cpp
  DEPS Threads::Threads spdlog::spdlog)
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS
  "SEMMAP_VERSION=\"${PROJECT_VERSION}\";SEMMAP_GIT_REVISION=\"${SEMMAP_GIT_REVISION}\"")
