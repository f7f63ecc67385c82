# SHARED: the custom OctoMap tree registers itself through a static member;
# in a static archive the linker drops that member from programs that only
# read .ot files (TOOLCHAIN.md pitfall 7).
semmap_add_library(map SHARED
  SOURCES map_options.cpp semantic_octree.cpp semantic_map.cpp map_io.cpp
          map_index.cpp map_view.cpp map_query.cpp map_export.cpp npz_writer.cpp map_keys.cpp map_file.cpp
          ray_cells.cpp planner_query.cpp object_calibration.cpp
  DEPS semmap::core semmap::camera Eigen3::Eigen octomap octomath)
# The toolchain links with --as-needed: a program that only reads .ot files
# references no symbol of ours, so the library (and the tree's registration)
# would be dropped. Every consumer keeps it (tests/map_registration checks).
target_link_options(semmap_map INTERFACE "LINKER:--no-as-needed")
# Keys (issue 15): Highway kernels compiled once per instruction set and
# dispatched at run time; no FMA contraction, so every target rounds alike
# and the map does not depend on the machine. The file re-includes itself.
target_link_libraries(semmap_map PRIVATE hwy::hwy)
set_source_files_properties(map_keys.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off"
  INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}"
  SKIP_PRECOMPILE_HEADERS ON)
# Sanitizer trees compile the kernels for the baseline target only: clang
# spent over five CPU-minutes instrumenting them for every x86 target, and
# the sanitizers check the same code at any one target.
if(SEMMAP_SANITIZE OR SEMMAP_SANITIZE_THREAD)
  set_property(SOURCE map_keys.cpp APPEND PROPERTY COMPILE_DEFINITIONS HWY_COMPILE_ONLY_STATIC=1)
endif()
