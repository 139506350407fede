# The AgenticNav harness: tools, episode loop, policies.
find_package(CURL REQUIRED)
add_library(agnav_agent cached_policy.cc harness.cc http_curl.cc openai_policy.cc policies.cc tools.cc)
add_library(agnav::agent ALIAS agnav_agent)
target_link_libraries(agnav_agent PUBLIC agnav::sim agnav::render agnav::nav agnav::store agnav::base
  PRIVATE CURL::libcurl)
