semmap_add_test(datasets_test
  SOURCES fixtures.cpp tum_test.cpp frames_reader_test.cpp osd_reader_test.cpp open_dataset_test.cpp
          frame_selection_test.cpp camera_file_test.cpp dataset_summary_test.cpp shared_data_test.cpp
  DEPS semmap::datasets)
