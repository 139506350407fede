# The AgenticNav harness: tools, episode loop, policies.
find_package(CURL REQUIRED)
# OpenCV from Debian's core/imgproc/imgcodecs -dev packages (they ship no CMake config).
find_library(OPENCV_CORE opencv_core REQUIRED)
find_library(OPENCV_IMGPROC opencv_imgproc REQUIRED)
find_library(OPENCV_IMGCODECS opencv_imgcodecs REQUIRED)
# The prompt templates, built in as string literals: kPrompts[] = {name, text}.
set(prompts "constexpr std::pair<const char*, const char*> kPrompts[] = {\n")
file(GLOB prompt_files ${CMAKE_CURRENT_SOURCE_DIR}/prompts/*.txt)
foreach(file IN LISTS prompt_files)
  get_filename_component(name ${file} NAME_WE)
  file(READ ${file} text)
  string(APPEND prompts "  {\"${name}\", R\"agnav_prompt(${text})agnav_prompt\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
endforeach()
string(APPEND prompts "};\n")
file(WRITE ${CMAKE_BINARY_DIR}/generated/agent/prompts_builtin.inc "${prompts}")

add_library(agnav_agent answer.cc batch.cc batch_api.cc cached_policy.cc endpoint.cc harness.cc http_curl.cc images.cc prompt.cc openai_policy.cc policies.cc policy_factory.cc tokens.cc tools.cc)
add_library(agnav::agent ALIAS agnav_agent)
target_link_libraries(agnav_agent PUBLIC agnav::sim agnav::render agnav::nav agnav::store agnav::base
  PRIVATE CURL::libcurl ${OPENCV_IMGCODECS} ${OPENCV_IMGPROC} ${OPENCV_CORE})
target_include_directories(agnav_agent SYSTEM PRIVATE /usr/include/opencv4)
target_include_directories(agnav_agent PRIVATE ${CMAKE_BINARY_DIR}/generated)
