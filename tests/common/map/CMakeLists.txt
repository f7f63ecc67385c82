foreach(unit map_options semantic_octree semantic_map free_space map_io planner_query)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${unit}_test.cpp)
    semmap_add_test(${unit}_test SOURCES ${unit}_test.cpp DEPS semmap::map)
  endif()
endforeach()
# Real kitchen frames against OctoMap's own ray casting (skips without
# ../shared/data).
semmap_add_test(full_ray_cast_test SOURCES full_ray_cast_test.cpp DEPS semmap::map semmap::datasets)
