# Durable sessions: the fault-injecting file layer, the journal, snapshots,
# the data folder and the journal's encoding of map updates (hence map and
# zstd, Debian's libzstd-dev).
find_package(zstd REQUIRED CONFIG)
semmap_add_library(persist
  SOURCES fault_file_system.cpp crc32c.cpp journal.cpp snapshot.cpp session_store.cpp
          update_codec.cpp
  DEPS semmap::core semmap::map spdlog::spdlog
  PRIVATE_DEPS zstd::libzstd_shared)
