// `agnav bench python`: the Python module's get_observations() in a Python
// loop against the C++ render of the same rig at the same pose, and two
// Simulators on two Python threads against one (bench/python_bench.py,
// installed as agnav.bench beside the extension).
#pragma once

#include <string>

#include "base/config.h"
#include "base/status.h"

namespace agnav::bench {

struct BenchPythonOptions {
  std::string dataset, scene;       // empty: one synthetic scene made under `work`
  std::string work = "bench-work";  // scratch directory
  int size = 512, views = 4, renders = 20;
  std::string python_dir;   // holds the agnav package (build/python)
  std::string interpreter;  // the Python the module was built for
};

// Runs `interpreter -m agnav.bench` with PYTHONPATH=python_dir. Keys:
// benchmark, scene, views, size, renders, python_rate_hz, cpp_rate_hz,
// python_over_cpp, two_threads_over_one, arrays.
Result<Json> BenchPython(const BenchPythonOptions& options);

}  // namespace agnav::bench
