# vlm/: the boundary to the vision-language model (DESIGN.md section 2),
# what changes when a provider changes. It owns the Policy interface and its
# chat messages (policy.h), the OpenAI-compatible client online
# (openai_policy.h) and through the Batch API (batch.h, batch_api.h), the
# rate limits and the outage gate (endpoint.h), the HTTP transport (http.h;
# libcurl, which no other module links), answer checking (answer.h), token
# estimates (tokens.h) and the response-cache decorator (cached_policy.h).
#
# It knows nothing of the harness and must not include agent/ (tools,
# prompts, the episode loop, the scripted policies) nor any module above
# it: base/ and store/ are all it links. A policy here sees the
# conversation, the tool schemas and where it is asked (vlm::AskedAt).
find_package(CURL REQUIRED)
add_library(agnav_vlm answer.cc batch.cc batch_api.cc budget.cc cached_policy.cc endpoint.cc http_curl.cc
  openai_errors.cc openai_options.cc openai_policy.cc openai_request.cc tokens.cc)
add_library(agnav::vlm ALIAS agnav_vlm)
target_link_libraries(agnav_vlm PUBLIC agnav::store agnav::base PRIVATE CURL::libcurl)
