semmap_add_test(forest_features_test SOURCES features_test.cpp DEPS semmap::forest)
