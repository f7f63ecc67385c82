file(GLOB SEMMAP_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
semmap_add_library(eval
  SOURCES ${SEMMAP_EVAL_SOURCES}
  DEPS semmap::camera semmap::datasets semmap::map)
