file(GLOB SEMMAP_FOREST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
semmap_add_library(forest
  SOURCES ${SEMMAP_FOREST_SOURCES}
  DEPS semmap::camera semmap::datasets
  PRIVATE_DEPS spdlog::spdlog)

# Fast labeller (issue 5): Highway kernels compiled once per instruction set
# and dispatched at run time. No FMA contraction, so SIMD lanes round like
# the reference labeller; the kernel file re-includes itself by name.
target_link_libraries(semmap_forest PRIVATE hwy::hwy)
set_source_files_properties(fast_labeller.cpp fast_labeller_kernels.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off"
  INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}"
  SKIP_PRECOMPILE_HEADERS ON)
