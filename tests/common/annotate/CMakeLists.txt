semmap_add_test(annotate_tools_test
  SOURCES annotate_tools_test.cpp
  DEPS semmap::annotate)
semmap_add_test(annotate_sequence_test
  SOURCES annotate_sequence_test.cpp
  DEPS semmap::annotate semmap::synth)
