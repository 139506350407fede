# agent/: the AgenticNav harness (paper section 3, DESIGN.md section 4),
# what changes when the method or an ablation changes. It owns the tools and
# their safety check (tools.h), the episode loop with its agentic memory
# (harness.h), the prompts (prompt.h, prompts/), the images it sends
# (images.h: views, the map image B_t), the scripted policies that answer
# it without a model (policies.h: oracle, random) and the factory that
# picks a policy for the `policy:` section (policy_factory.h).
#
# The model is vlm/'s: agent/ links agnav::vlm and asks a model only
# through its Policy interface; only the factory names vlm/'s policies (it
# sees both rooms). Nothing here speaks HTTP or reads a provider's answer
# beyond vlm/answer.h, and agent/ includes no module above it (jobs/,
# review/, bench/, cli/, python/).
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
agnav_write_if_changed(${CMAKE_BINARY_DIR}/generated/agent/prompts_builtin.inc "${prompts}")

add_library(agnav_agent harness.cc images.cc prompt.cc policies.cc policy_factory.cc tools.cc)
add_library(agnav::agent ALIAS agnav_agent)
target_link_libraries(agnav_agent PUBLIC agnav::vlm agnav::sim agnav::render agnav::nav agnav::store
  agnav::base PRIVATE ${OPENCV_IMGCODECS} ${OPENCV_IMGPROC} ${OPENCV_CORE})
target_include_directories(agnav_agent SYSTEM PRIVATE /usr/include/opencv4)
target_include_directories(agnav_agent PRIVATE ${CMAKE_BINARY_DIR}/generated)
