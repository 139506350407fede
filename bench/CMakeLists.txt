# `agnav bench ...`: every benchmark, beside cli/ and off the run path (so
# sim/ and jobs/ need not link the importers). Each figure is a ratio
# against a baseline measured in the same run.
add_library(agnav_bench ingest_bench.cc nav_bench.cc render_bench.cc replay_bench.cc
  python_bench.cc report_bench.cc scene_bench.cc step_bench.cc)
add_library(agnav::bench ALIAS agnav_bench)
target_link_libraries(agnav_bench PUBLIC agnav::jobs agnav::agent agnav::vlm agnav::report agnav::sim
  agnav::ingest agnav::render agnav::nav agnav::store agnav::base PRIVATE agnav_warnings)
target_include_directories(agnav_bench SYSTEM PRIVATE /usr/include/opencv4)
