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
# Sanitizer trees compile the kernels for the baseline target only (the
# sanitizers check the same code at any one target). Under clang, ASan's
# stack instrumentation, UBSan and fuzzing coverage of these templated
# kernels took 156 CPU-s for this one file (45 s with ASan of the heap only;
# measured with clang 14 at -O1): the kernels keep ASan on every load and
# store, and the fuzz targets do not reach them.
if(SEMMAP_SANITIZE OR SEMMAP_SANITIZE_THREAD)
  set_property(SOURCE fast_labeller.cpp fast_labeller_kernels.cpp APPEND PROPERTY COMPILE_DEFINITIONS HWY_COMPILE_ONLY_STATIC=1)
endif()
# The ASan+UBSan tree (.ci/run, scripts/fuzz.sh) runs the file, map and
# image tests and the fuzz targets, none of which reaches the kernels, yet
# instrumenting them cost clang 14 over 90 CPU-s at -O1 even with the stack
# and UBSan checks off: the kernels are compiled there without sanitizers.
# ThreadSanitizer's tree instruments them (fast_labeller_test runs there).
if(SEMMAP_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set_property(SOURCE fast_labeller_kernels.cpp APPEND PROPERTY COMPILE_OPTIONS -fno-sanitize=all)
endif()
