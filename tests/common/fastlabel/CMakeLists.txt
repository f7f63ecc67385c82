# The fast labeller (issue 5) against the reference labeller.
semmap_add_test(fast_labeller_test SOURCES fast_labeller_test.cpp DEPS semmap::forest semmap::datasets hwy::hwy)
