semmap_add_test(synth_test
  SOURCES scene_test.cpp render_test.cpp trajectory_test.cpp sequence_test.cpp
  DEPS semmap::synth semmap::datasets)
