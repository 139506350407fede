# The built-in episode sets, compiled in as string literals.
set(sets "constexpr std::pair<const char*, const char*> kEpisodeSets[] = {\n")
file(GLOB set_files ${CMAKE_CURRENT_SOURCE_DIR}/episode_sets/*.txt)
foreach(file IN LISTS set_files)
  get_filename_component(name ${file} NAME_WE)
  file(READ ${file} text)
  string(APPEND sets "  {\"${name}\", R\"agnav_set(${text})agnav_set\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
endforeach()
string(APPEND sets "};\n")
agnav_write_if_changed(${CMAKE_BINARY_DIR}/generated/jobs/episode_sets_builtin.inc "${sets}")

add_library(agnav_jobs demo.cc episode_run.cc episode_sets.cc forecast.cc forecast_prior.cc
  forecast_text.cc local_workers.cc merge.cc provider_watch.cc run.cc run_config.cc run_lock.cc
  run_plan.cc scene_cache.cc shard.cc status.cc)
add_library(agnav::jobs ALIAS agnav_jobs)
target_link_libraries(agnav_jobs PUBLIC agnav::agent agnav::vlm agnav::report agnav::sim agnav::nav agnav::store agnav::base)
target_include_directories(agnav_jobs PRIVATE ${CMAKE_BINARY_DIR}/generated)
