# Reviewing finished runs against their scenes: the HTML report (views
# redrawn as the model saw them) and trajectory import. Above sim/, agent/
# and report/; report/ itself stays simulator-free.
add_library(agnav_review html_report.cc import.cc output_dir.cc)
add_library(agnav::review ALIAS agnav_review)
target_link_libraries(agnav_review PUBLIC agnav::agent agnav::report agnav::sim agnav::render agnav::store
  agnav::base PRIVATE agnav_warnings)
