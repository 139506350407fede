// `agnav bench python`: the Python module's get_observations() in a Python
// loop against the C++ render of the same rig at the same pose, two
// Simulators on two Python threads against one, and agnav.vlnce's VectorEnv
// of two Envs (one render thread each) against one Env, in env steps/s
// (bench/python_bench.py, installed as agnav.bench beside the extension).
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
// python_over_cpp, two_threads_over_one, arrays; with a split over the
// scene also env_step_rate_hz, env_cpp_rate_hz, env_step_over_cpp,
// vector_env_steps_per_s, single_env_steps_per_s, vector_env_over_single.
Result<Json> BenchPython(const BenchPythonOptions& options);

}  // namespace agnav::bench
