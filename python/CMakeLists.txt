# `import agnav`: the extension _agnav and its package, built into
# build/python/agnav/ (PYTHONPATH=build/python). -DAGNAV_PYTHON=OFF skips it.
# The interpreter: Python_EXECUTABLE as the top-level CMakeLists chose it.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 REQUIRED CONFIG)
# The module definition, then one file per area of the API (binding.h).
pybind11_add_module(agnav_python agnav_module.cc bind_convert.cc bind_dataset.cc bind_metrics.cc
  bind_pathfinder.cc bind_simulator.cc bind_tools.cc)
set_target_properties(agnav_python PROPERTIES
  OUTPUT_NAME _agnav
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/agnav)
target_link_libraries(agnav_python PRIVATE agnav::sim agnav::agent agnav::report agnav::render
  agnav::nav agnav::store agnav::base agnav_warnings)
configure_file(agnav/__init__.py ${CMAKE_BINARY_DIR}/python/agnav/__init__.py @ONLY)
# The package's modules (setup.py ships whatever lands in build/python/agnav).
foreach(module actions baselines config episodes follower geometry habitat habitat_config measures rotations
        sensors simulator task vector_env vlnce)
  configure_file(agnav/${module}.py ${CMAKE_BINARY_DIR}/python/agnav/${module}.py COPYONLY)
endforeach()
configure_file(agnav/_agnav.pyi ${CMAKE_BINARY_DIR}/python/agnav/_agnav.pyi COPYONLY)
configure_file(agnav/py.typed ${CMAKE_BINARY_DIR}/python/agnav/py.typed COPYONLY)
# agnav.bench (`agnav bench python`) lives with the other benchmarks.
configure_file(${PROJECT_SOURCE_DIR}/bench/python_bench.py ${CMAKE_BINARY_DIR}/python/agnav/bench.py
  COPYONLY)
set(AGNAV_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the module's interpreter")
