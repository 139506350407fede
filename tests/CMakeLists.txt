# One GoogleTest binary per module, mirroring the source tree.
set(AGNAV_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "shared test data")

# COST: the seconds its slowest tests take, so that a first `ctest -j`
# (no CTestCostData.txt yet) starts them first instead of last.
function(agnav_test name)
  cmake_parse_arguments(T "" "COST" "SOURCES;LIBS" ${ARGN})
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} agnav_test_util GTest::gtest_main agnav_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 COST ${T_COST})
endfunction()

include(GoogleTest)
add_library(agnav_test_util STATIC test_util.cc scene_builder.cc)
target_link_libraries(agnav_test_util PUBLIC agnav::base agnav::store GTest::gtest)
target_compile_definitions(agnav_test_util PRIVATE
  AGNAV_SHARED_DATA="${AGNAV_SHARED_DATA}"
  AGNAV_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  AGNAV_BINARY="$<TARGET_FILE:agnav>")

# The loopback fake server (Debian builds cpp-httplib as a library).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(agnav_fake_openai STATIC fake_openai.cc fake_batch.cc)
target_link_libraries(agnav_fake_openai PUBLIC agnav::base PkgConfig::HTTPLIB)
# The provider-facing tests' one fixture: a dataset, run configs against the
# fake server, runs on a virtual clock, what a run stored (provider_fixture.h).
add_library(agnav_provider_fixture STATIC provider_fixture.cc)
target_link_libraries(agnav_provider_fixture PUBLIC agnav::jobs agnav::ingest agnav_fake_openai
  agnav_test_util agnav_warnings)
agnav_test(base_test SOURCES
  base/status_test.cc base/sha256_test.cc base/config_test.cc base/file_test.cc
  base/progress_test.cc base/png_test.cc base/thread_pool_test.cc base/redact_test.cc base/utf8_test.cc
  LIBS agnav::base)
agnav_test(store_test SOURCES
  store/sqlite_test.cc store/pack_test.cc store/dataset_test.cc store/run_store_test.cc
  LIBS agnav::store)
agnav_test(ingest_test SOURCES
  ingest/scene_import_test.cc ingest/episodes_test.cc ingest/synth_test.cc ingest/ingest_test.cc
  ingest/synth_episodes_test.cc
  LIBS agnav::ingest)
agnav_test(cli_test SOURCES cli/cli_test.cc cli/sim_cli_test.cc cli/run_cli_test.cc
  cli/report_html_test.cc cli/boundary_cli_test.cc cli/bad_files_cli_test.cc
  cli/run_lock_cli_test.cc cli/protocol_cli_test.cc cli/stats_cli_test.cc
  cli/report_viewer_test.cc cli/habitat_parity_cli_test.cc
  COST 10 LIBS agnav::base agnav::store agnav_fake_openai ${OPENCV_CORE} ${OPENCV_IMGCODECS})
# The viewer test decodes Chromium's screenshots with OpenCV.
target_include_directories(cli_test SYSTEM PRIVATE /usr/include/opencv4)
add_dependencies(cli_test agnav)  # the only tests that run the binary
agnav_test(sim_test SOURCES sim/scene_session_test.cc LIBS agnav::sim agnav::ingest)
agnav_test(nav_test SOURCES
  nav/navmesh_test.cc nav/query_test.cc nav/habitat_query_test.cc nav/motion_test.cc nav/climb_test.cc
  LIBS agnav::nav agnav::store ${RECAST_LIB} ${DETOUR_LIB})
# climb_test bakes habitat-sim's pipeline against Recast/Detour directly.
target_include_directories(nav_test PRIVATE /usr/include/recastnavigation)
agnav_test(render_test SOURCES render/renderer_test.cc LIBS agnav::render agnav::store)
find_library(TEST_STB_LIB stb REQUIRED)
# agnav's pixels against a GL reference on Mesa's software OpenGL (OSMesa,
# llvmpipe) that reads the meshes with Assimp itself (gl_reference.h).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
agnav_test(gl_reference_test SOURCES render/gl_reference_test.cc render/gl_reference.cc
  LIBS agnav::render agnav::ingest PkgConfig::OSMESA assimp::assimp ${TEST_STB_LIB})
agnav_test(agent_test SOURCES agent/tools_test.cc agent/harness_test.cc
  LIBS agnav::agent ${TEST_STB_LIB})
agnav_test(vlm_test SOURCES vlm/cache_test.cc vlm/tokens_test.cc LIBS agnav::vlm)
agnav_test(report_test SOURCES report/metrics_test.cc report/dtw_test.cc report/tables_test.cc report/stats_test.cc report/power_test.cc LIBS agnav::report)
agnav_test(jobs_test SOURCES jobs/run_test.cc jobs/shard_test.cc jobs/merge_test.cc LIBS agnav::jobs agnav::ingest)
agnav_test(review_test SOURCES review/html_views_test.cc LIBS agnav::review agnav::jobs agnav::ingest)
agnav_test(openai_test SOURCES vlm/openai_test.cc LIBS agnav_provider_fixture)
# The model boundary: providers' rules, refusals, malformed answers, transport changes.
agnav_test(boundary_test SOURCES vlm/boundary_test.cc vlm/outage_test.cc COST 15 LIBS agnav_provider_fixture)
# Damaged stores, a full disk, an unwritable cache, against the fake server.
agnav_test(damaged_store_test SOURCES jobs/damaged_store_test.cc LIBS agnav_provider_fixture)
# Runs killed with -9 and stopped with signals, against the fake server.
agnav_test(crash_test SOURCES jobs/crash_test.cc COST 12 LIBS agnav_provider_fixture)
add_dependencies(crash_test agnav)
# policy.mode: batch against the fake Batch API: rounds, resume by polling, expiry, cost.
agnav_test(batch_test SOURCES jobs/batch_test.cc COST 18 LIBS agnav_provider_fixture)
# The spending limit: a half budget, its resume, shards under one limit, exit 8.
agnav_test(budget_test SOURCES jobs/budget_test.cc LIBS agnav_provider_fixture)
add_dependencies(budget_test agnav)
add_dependencies(batch_test agnav)
# `agnav run --plan`'s forecast: priors from runs against the fake server, resume, power.
agnav_test(forecast_test SOURCES jobs/forecast_test.cc LIBS agnav_provider_fixture)
add_dependencies(forecast_test agnav)
# A real Slurm array job and requeue (skipped without a controller, unless
# AGNAV_REQUIRE_SLURM=1 as in .ci/run, which starts one).
add_test(NAME SlurmTest.ArrayJobMergesToTheLocalRunAndUsr1Requeues
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:agnav> ${CMAKE_SOURCE_DIR})
set_tests_properties(SlurmTest.ArrayJobMergesToTheLocalRunAndUsr1Requeues PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 900 COST 40)

# The Python module's pytest suite (tests/python), against the agnav binary.
if(AGNAV_PYTHON)
  add_test(NAME PythonModule.pytest
    COMMAND ${AGNAV_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(PythonModule.pytest PROPERTIES TIMEOUT 600 COST 12 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;AGNAV_BINARY=$<TARGET_FILE:agnav>;AGNAV_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  # pip install ./python into a fresh venv (offline, Debian's setuptools and wheel).
  add_test(NAME PythonPackage.PipInstallsIntoAVenv
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/pip_install_test.sh ${AGNAV_PYTHON_EXECUTABLE}
            ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  set_tests_properties(PythonPackage.PipInstallsIntoAVenv PROPERTIES TIMEOUT 600)
endif()

# The container image's runtime stage: the Debian packages the built
# binaries load, and only those (container/runtime-packages.sh).
add_test(NAME Container.RuntimePackagesAreTheLibrariesTheBinariesLoad
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/container/runtime_packages_test.sh ${CMAKE_SOURCE_DIR}
          $<TARGET_FILE:agnav> $<$<BOOL:${AGNAV_PYTHON}>:$<TARGET_FILE:agnav_python>>)

# The house's rules: every #include "module/..." is of a module the file's
# target links, the module graph has no cycle, and includes are sorted.
find_program(AGNAV_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME Layering.IncludesFollowTheLinks
  COMMAND ${AGNAV_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.py ${CMAKE_SOURCE_DIR})
