semmap_add_test(map_views_test
  SOURCES map_views_test.cpp map_export_test.cpp views_fixture.cpp
  DEPS semmap::map semmap::synth)
