# Durable sessions: the fault-injecting file layer, the journal,
# snapshots and the data folder. Above map: it journals map updates.
semmap_add_library(persist
  SOURCES fault_file_system.cpp crc32c.cpp journal.cpp snapshot.cpp
          session_store.cpp
  DEPS semmap::core spdlog::spdlog)
