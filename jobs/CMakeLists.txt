add_library(agnav_jobs bench_replay.cc bench_step.cc html_report.cc import.cc local_workers.cc merge.cc run.cc scene_cache.cc shard.cc)
add_library(agnav::jobs ALIAS agnav_jobs)
target_link_libraries(agnav_jobs PUBLIC agnav::agent agnav::report agnav::store agnav::base PRIVATE agnav::ingest)
