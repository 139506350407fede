add_library(agnav_report bench_report.cc dtw.cc export.cc metrics.cc rescore.cc)
add_library(agnav::report ALIAS agnav_report)
target_link_libraries(agnav_report PUBLIC agnav::store agnav::base)
