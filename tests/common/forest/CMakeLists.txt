semmap_add_test(forest_features_test SOURCES features_test.cpp DEPS semmap::forest)
semmap_add_test(forest_training_test SOURCES training_test.cpp DEPS semmap::forest)
# The geometric feature families (issue 23).
semmap_add_test(forest_geometry_test SOURCES geometry_features_test.cpp DEPS semmap::forest)
# Model-file parsing under hostile input; the lead also builds it with
# SEMMAP_SANITIZE=ON (ASan + UBSan) in CI.
semmap_add_test(forest_io_test SOURCES forest_io_test.cpp DEPS semmap::forest)
if(TARGET semmap_synth)
  semmap_add_test(forest_learning_test SOURCES learning_test.cpp DEPS semmap::forest semmap::eval semmap::synth)
endif()
# The fast labeller (issue 5) against the reference labeller.
semmap_add_test(fast_labeller_test SOURCES fast_labeller_test.cpp DEPS semmap::forest semmap::datasets hwy::hwy)
