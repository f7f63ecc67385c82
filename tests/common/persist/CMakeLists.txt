semmap_add_test(persist_test
  SOURCES file_system_test.cpp journal_test.cpp snapshot_test.cpp session_store_test.cpp
          update_codec_test.cpp
  DEPS semmap::persist)
