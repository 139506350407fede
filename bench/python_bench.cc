#include "bench/python_bench.h"

#include <cstdlib>
#include <filesystem>

#include "base/file.h"
#include "ingest/ingest.h"

namespace agnav::bench {
namespace {

std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

Result<Json> BenchPython(const BenchPythonOptions& o) {
  std::string dataset = o.dataset, scene = o.scene;
  if (dataset.empty()) {
    ingest::SynthOptions synth;
    synth.out_dir = o.work + "/python-synth";
    synth.scenes = 1;
    synth.episodes = 2;
    dataset = o.work + "/python-ds";
    if (!std::filesystem::exists(dataset + "/dataset.sqlite")) {
      ASSIGN_OR_RETURN(auto made, ingest::SynthAndIngest(synth, dataset));
      (void)made;
    }
    scene = "synth_000";
  }
  std::error_code ec;
  std::filesystem::create_directories(o.work, ec);
  const std::string out = o.work + "/python-bench.json";
  const std::string cmd = "PYTHONPATH=" + ShellQuote(o.python_dir) + " " +
                          ShellQuote(o.interpreter) + " -m agnav.bench --dataset " +
                          ShellQuote(dataset) + " --scene " + ShellQuote(scene) + " --size " +
                          std::to_string(o.size) + " --views " + std::to_string(o.views) +
                          " --renders " + std::to_string(o.renders) + " > " + ShellQuote(out);
  if (std::system(cmd.c_str()) != 0) return Status::Internal("bench python failed: " + cmd);
  ASSIGN_OR_RETURN(std::string text, ReadFile(out));
  Json j = Json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("python_rate_hz") || !j.contains("cpp_rate_hz") ||
      !j.contains("python_over_cpp") || !j.contains("two_threads_over_one")) {
    return Status::Internal("bench python: no result in " + out);
  }
  return j;
}

}  // namespace agnav::bench
