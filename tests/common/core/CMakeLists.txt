semmap_add_test(core_test SOURCES status_test.cpp class_table_test.cpp strings_test.cpp progress_test.cpp
  json_test.cpp byte_io_test.cpp DEPS semmap::core)
