# The paper's published numbers, built in as a string literal (`--baselines paper`).
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/baselines/agenticnav-paper.yaml baselines_text)
agnav_write_if_changed(${CMAKE_BINARY_DIR}/generated/report/baselines_builtin.inc
  "constexpr const char* kBaselinesPaper = R\"agnav_baselines(${baselines_text})agnav_baselines\";\n")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/baselines/agenticnav-paper.yaml)

add_library(agnav_report dtw.cc export.cc metrics.cc power.cc rescore.cc stats.cc tables.cc)
add_library(agnav::report ALIAS agnav_report)
target_link_libraries(agnav_report PUBLIC agnav::store agnav::base)
target_include_directories(agnav_report PRIVATE ${CMAKE_BINARY_DIR}/generated)
