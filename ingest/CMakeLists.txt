add_library(agnav_ingest
  dataset_info.cc episodes.cc geodesic_check.cc glb_writer.cc ingest.cc mesh_precheck.cc scene_import.cc synth_apartment.cc synth_episodes.cc synth_textures.cc)
add_library(agnav::ingest ALIAS agnav_ingest)
target_link_libraries(agnav_ingest
  PUBLIC agnav::base agnav::store agnav::nav
  PRIVATE assimp::assimp Threads::Threads)
