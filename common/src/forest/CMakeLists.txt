file(GLOB SEMMAP_FOREST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
semmap_add_library(forest
  SOURCES ${SEMMAP_FOREST_SOURCES}
  DEPS semmap::camera semmap::datasets
  PRIVATE_DEPS spdlog::spdlog)
