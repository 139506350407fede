#include "jobs/local_workers.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "base/file.h"

extern char** environ;

namespace agnav::jobs {

std::string SelfExecutable() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("agnav") : p.string();
}

Result<std::vector<WorkerResult>> RunLocalShards(const std::string& agnav,
                                                 const std::string& config_path,
                                                 const std::string& run_dir, int n,
                                                 const std::vector<std::string>& extra) {
  RETURN_IF_ERROR(MakeDirs(run_dir));
  std::vector<WorkerResult> out(n);
  std::vector<pid_t> pids(n, -1);
  std::vector<std::string> json_files(n);
  for (int i = 0; i < n; ++i) {
    WorkerResult& w = out[i];
    w.shard = Shard{i, n, "local worker"};
    const std::string base = run_dir + "/shard-" + std::to_string(i) + "-of-" + std::to_string(n);
    w.log = base + ".log";
    json_files[i] = base + ".json";
    std::vector<std::string> args = {agnav,       "--json",  "run",
                                     config_path, "--shard", w.shard.ToString()};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, json_files[i].c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, w.log.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int rc = posix_spawn(&pids[i], agnav.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
      for (int j = 0; j < i; ++j) kill(pids[j], SIGTERM);
      for (int j = 0; j < i; ++j) waitpid(pids[j], nullptr, 0);
      return Status::IoError(agnav + ": cannot start a worker: " + std::strerror(rc));
    }
  }
  for (int i = 0; i < n; ++i) {
    int status = 0;
    while (waitpid(pids[i], &status, 0) < 0 && errno == EINTR) {
    }
    out[i].exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    auto text = ReadFile(json_files[i]);
    if (text.ok()) {
      out[i].summary = Json::parse(*text, nullptr, false);
      if (out[i].summary.is_discarded()) out[i].summary = nullptr;
    }
    std::error_code ec;
    std::filesystem::remove(json_files[i], ec);
  }
  return out;
}

}  // namespace agnav::jobs
