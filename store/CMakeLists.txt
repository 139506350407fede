add_library(agnav_store dataset.cc fault_vfs.cc pack.cc response_cache.cc run_store.cc spend_ledger.cc sqlite.cc zstd_codec.cc)
add_library(agnav::store ALIAS agnav_store)
# SQLite and zstd stay private: no store/ header includes theirs.
target_link_libraries(agnav_store
  PUBLIC agnav::base
  PRIVATE SQLite::SQLite3 PkgConfig::ZSTD)
