# The AgenticNav harness: tools, episode loop, policies.
add_library(agnav_agent harness.cc policies.cc tools.cc)
add_library(agnav::agent ALIAS agnav_agent)
target_link_libraries(agnav_agent PUBLIC agnav::sim agnav::render agnav::nav agnav::store agnav::base)
