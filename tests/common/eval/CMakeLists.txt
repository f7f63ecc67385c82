semmap_add_test(eval_test SOURCES segmentation_metrics_test.cpp DEPS semmap::eval)
semmap_add_test(object_eval_test SOURCES object_eval_test.cpp DEPS semmap::eval)
