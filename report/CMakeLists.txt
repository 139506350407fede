add_library(agnav_report dtw.cc export.cc metrics.cc rescore.cc)
add_library(agnav::report ALIAS agnav_report)
target_link_libraries(agnav_report PUBLIC agnav::store agnav::base)
