semmap_add_test(datasets_test
  SOURCES fixtures.cpp tum_test.cpp
  DEPS semmap::datasets)
