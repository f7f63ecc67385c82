semmap_add_test(eval_test SOURCES segmentation_metrics_test.cpp DEPS semmap::eval)
