find_package(embree 3 REQUIRED)
find_library(STB_LIB stb REQUIRED)
add_library(agnav_render image_io.cc options.cc renderer.cc shade_avx2.cc)
add_library(agnav::render ALIAS agnav_render)
target_link_libraries(agnav_render PUBLIC agnav::base agnav::store PRIVATE embree ${STB_LIB})
# The portable and the AVX2 shader must round alike: no fused multiply-adds
# but the ones written out (_mm256_fmadd_ps).
target_compile_options(agnav_render PRIVATE -ffp-contract=off)
