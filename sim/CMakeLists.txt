# The simulator seam below agent/: one scene session (pack -> navmesh ->
# queries -> render scene) and the render benchmark over it.
add_library(agnav_sim scene_session.cc sim_bench.cc)
add_library(agnav::sim ALIAS agnav_sim)
target_link_libraries(agnav_sim PUBLIC agnav::base agnav::store agnav::nav agnav::render
  PRIVATE agnav::ingest)
