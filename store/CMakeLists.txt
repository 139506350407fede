add_library(agnav_store dataset.cc pack.cc sqlite.cc zstd_codec.cc)
add_library(agnav::store ALIAS agnav_store)
target_link_libraries(agnav_store
  PUBLIC agnav::base SQLite::SQLite3
  PRIVATE PkgConfig::ZSTD)
