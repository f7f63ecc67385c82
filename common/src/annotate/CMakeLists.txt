# The annotation tool (SPEC §7): tools, seed projection (eq. 4.11), map
# propagation, operation files and the batch writer. No GUI here: the
# interactive window lives in the client, the only place HighGUI is linked.
find_package(nlohmann_json 3 REQUIRED)
file(GLOB SEMMAP_ANNOTATE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
semmap_add_library(annotate
  SOURCES ${SEMMAP_ANNOTATE_SOURCES}
  DEPS semmap::camera semmap::datasets semmap::eval semmap::map
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
