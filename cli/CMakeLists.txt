set(cli_sources main.cc command.cc parse.cc dataset_cmd.cc ingest_cmd.cc synth_cmd.cc demo_cmd.cc
  merge_cmd.cc nav_cmd.cc render_cmd.cc import_cmd.cc report_cmd.cc rescore_cmd.cc run_cmd.cc cache_cmd.cc)
if(AGNAV_BENCH)
  add_executable(agnav ${cli_sources} bench_cmd.cc)
  target_link_libraries(agnav PRIVATE agnav::bench)
  # bench_cmd.cc compiles on its own, outside the unity unit: only it takes
  # the Python module's paths (`agnav bench python` runs the built module
  # with its interpreter), so turning the module on recompiles it alone.
  set_source_files_properties(bench_cmd.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  if(AGNAV_PYTHON)
    set_source_files_properties(bench_cmd.cc PROPERTIES COMPILE_DEFINITIONS
      "AGNAV_PYTHON_DIR=\"${CMAKE_BINARY_DIR}/python\";AGNAV_PYTHON_INTERPRETER=\"${AGNAV_PYTHON_INTERPRETER}\"")
  endif()
else()
  add_executable(agnav ${cli_sources} no_bench_cmd.cc)
  # Outside the unity unit too, so that unit is the same in both builds.
  set_source_files_properties(no_bench_cmd.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
endif()
target_link_libraries(agnav PRIVATE agnav::review agnav::jobs agnav::agent agnav::vlm agnav::report
  agnav::sim agnav::ingest agnav::render agnav::nav agnav::store agnav::base CLI11::CLI11)
set_target_properties(agnav PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
