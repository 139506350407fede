add_executable(agnav main.cc command.cc parse.cc dataset_cmd.cc ingest_cmd.cc synth_cmd.cc bench_cmd.cc demo_cmd.cc
  merge_cmd.cc nav_cmd.cc render_cmd.cc import_cmd.cc report_cmd.cc rescore_cmd.cc run_cmd.cc cache_cmd.cc)
target_link_libraries(agnav PRIVATE agnav::bench agnav::review agnav::jobs agnav::agent agnav::vlm agnav::report agnav::sim agnav::ingest agnav::render agnav::nav agnav::store agnav::base CLI11::CLI11)
set_target_properties(agnav PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
if(AGNAV_PYTHON)
  # `agnav bench python` runs the built module with its interpreter.
  target_compile_definitions(agnav PRIVATE AGNAV_PYTHON_DIR="${CMAKE_BINARY_DIR}/python"
    AGNAV_PYTHON_INTERPRETER="${AGNAV_PYTHON_INTERPRETER}")
endif()
