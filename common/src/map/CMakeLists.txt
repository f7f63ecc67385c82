# SHARED: the custom OctoMap tree registers itself through a static member;
# in a static archive the linker drops that member from programs that only
# read .ot files (TOOLCHAIN.md pitfall 7).
semmap_add_library(map SHARED
  SOURCES map_options.cpp semantic_octree.cpp semantic_map.cpp map_io.cpp
          map_index.cpp map_view.cpp map_query.cpp map_export.cpp
  DEPS semmap::core semmap::camera Eigen3::Eigen octomap octomath)
# The toolchain links with --as-needed: a program that only reads .ot files
# references no symbol of ours, so the library (and the tree's registration)
# would be dropped. Every consumer keeps it (tests/map_registration checks).
target_link_options(semmap_map INTERFACE "LINKER:--no-as-needed")
