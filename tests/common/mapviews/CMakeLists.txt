semmap_add_test(map_views_test
  SOURCES map_views_test.cpp map_export_test.cpp map_file_test.cpp views_fixture.cpp
  DEPS semmap::map semmap::synth)
semmap_add_test(map_render_test
  SOURCES map_render_test.cpp views_fixture.cpp
  DEPS semmap::map semmap::synth)
semmap_add_test(map_query_test
  SOURCES map_query_test.cpp
  DEPS semmap::map)
semmap_add_test(object_calibration_test
  SOURCES object_calibration_test.cpp
  DEPS semmap::map)
semmap_add_test(object_instances_test
  SOURCES object_instances_test.cpp synthetic_instances_test.cpp
  DEPS semmap::map semmap::synth)
