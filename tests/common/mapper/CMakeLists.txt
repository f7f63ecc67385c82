semmap_add_test(mapper_test SOURCES mapper_test.cpp DEPS semmap::mapper)
