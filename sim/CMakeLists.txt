# The simulator seam below agent/: one scene session (pack -> navmesh ->
# queries -> render scene).
add_library(agnav_sim episode_facts.cc options.cc scene_session.cc)
add_library(agnav::sim ALIAS agnav_sim)
target_link_libraries(agnav_sim PUBLIC agnav::base agnav::store agnav::nav agnav::render)
