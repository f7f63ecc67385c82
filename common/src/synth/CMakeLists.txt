# Synthetic tabletop scenes: generator, ray-cast renderer, trajectories and
# the TUM-layout writer front end (needs datasets for TumWriter).
file(GLOB SEMMAP_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
semmap_add_library(synth
  SOURCES ${SEMMAP_SYNTH_SOURCES}
  DEPS semmap::camera semmap::datasets)
