add_library(agnav_jobs run.cc)
add_library(agnav::jobs ALIAS agnav_jobs)
target_link_libraries(agnav_jobs PUBLIC agnav::agent agnav::report agnav::store agnav::base)
