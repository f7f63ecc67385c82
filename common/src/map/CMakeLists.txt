# SHARED: the custom OctoMap tree registers itself through a static member;
# in a static archive the linker drops that member from programs that only
# read .ot files (TOOLCHAIN.md pitfall 7).
semmap_add_library(map SHARED
  SOURCES map_options.cpp semantic_octree.cpp semantic_map.cpp map_io.cpp
          map_index.cpp map_view.cpp map_query.cpp map_export.cpp
  DEPS semmap::core semmap::camera Eigen3::Eigen octomap octomath)
