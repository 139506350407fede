add_library(agnav_base
  base64.cc clock.cc config.cc crc32.cc json.cc json_stream.cc file.cc log.cc png.cc progress.cc redact.cc sha256.cc utf8.cc status.cc stop_signal.cc thread_pool.cc)
add_library(agnav::base ALIAS agnav_base)
# Headers are included by their module path ("nav/query.h"). Every target
# reaches the source root through agnav::base; which modules a file may
# include is the list its target links (tests/check_layering.py, ctest
# Layering.IncludesFollowTheLinks).
target_include_directories(agnav_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(agnav_base
  PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen spdlog::spdlog Threads::Threads agnav_warnings
  PRIVATE yaml-cpp OpenSSL::Crypto ZLIB::ZLIB)
