# The registration test of TOOLCHAIN.md pitfall 7: one process writes a
# .ot file of every tree size, another that links the engine but references none
# of its symbols reads it through OctoMap's factory.
add_executable(map_registration_write write_tree.cpp)
target_link_libraries(map_registration_write PRIVATE semmap::map)
semmap_warnings(map_registration_write)

add_executable(map_registration_read read_tree.cpp)
target_link_libraries(map_registration_read PRIVATE semmap::map octomap)
semmap_warnings(map_registration_read)

set(_trees ${CMAKE_CURRENT_BINARY_DIR}/registration)
add_test(NAME map_registration.write COMMAND map_registration_write ${_trees})
set_tests_properties(map_registration.write PROPERTIES FIXTURES_SETUP map_registration_file)
add_test(NAME map_registration.read COMMAND map_registration_read ${_trees})
set_tests_properties(map_registration.read PROPERTIES FIXTURES_REQUIRED map_registration_file)

# The control: the same tree code in a STATIC archive loses its registration
# in a read-only program, so this reader must fail. If it ever passes, the
# test above has stopped proving anything.
add_library(map_registration_static_probe STATIC ${PROJECT_SOURCE_DIR}/common/src/map/semantic_octree.cpp)
target_include_directories(map_registration_static_probe PUBLIC ${PROJECT_SOURCE_DIR}/common/include)
target_link_libraries(map_registration_static_probe PUBLIC octomap octomath)
add_executable(map_registration_read_static read_tree.cpp)
target_link_libraries(map_registration_read_static PRIVATE map_registration_static_probe octomap)
add_test(NAME map_registration.static_archive_loses_registration
         COMMAND map_registration_read_static ${_trees})
set_tests_properties(map_registration.static_archive_loses_registration PROPERTIES
  FIXTURES_REQUIRED map_registration_file WILL_FAIL TRUE)

# Issue 21: the exports other tools open. The writer produces the bytes
# ExportMap serves (writeMapFile); the reader links liboctomap alone.
add_executable(map_export_write write_exports.cpp)
target_include_directories(map_export_write PRIVATE ${PROJECT_SOURCE_DIR}/tests/common/map)
target_link_libraries(map_export_write PRIVATE semmap::map)
semmap_warnings(map_export_write)

add_executable(map_export_read_stock read_exports_stock.cpp)
target_link_libraries(map_export_read_stock PRIVATE octomap octomath)
semmap_warnings(map_export_read_stock)

set(_exports ${CMAKE_CURRENT_BINARY_DIR}/export)
add_test(NAME map_export.write COMMAND map_export_write ${_exports} ${_exports}.expect)
set_tests_properties(map_export.write PROPERTIES FIXTURES_SETUP map_export_files)
add_test(NAME map_export.stock_octomap_reads_ot_and_bt
         COMMAND map_export_read_stock ${_exports} ${_exports}.expect)
set_tests_properties(map_export.stock_octomap_reads_ot_and_bt PROPERTIES
  FIXTURES_REQUIRED map_export_files)
