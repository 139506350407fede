#include "base/thread_pool.h"

#include <algorithm>
#include <cfenv>

namespace agnav {

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) threads = std::max(1u, std::thread::hardware_concurrency());
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { WorkerLoop(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::RunTasks(int worker) {
  for (int i = next_++; i < n_; i = next_++) (*fn_)(i, worker);
}

void ThreadPool::WorkerLoop(int worker) {
  bool initialised = false;
  int seen = 0;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    if (!initialised && init_) init_();
    initialised = true;
    RunTasks(worker);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--busy_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::ParallelFor(int n, const std::function<void(int, int)>& fn) {
  std::lock_guard<std::mutex> call(call_mu_);
  // The caller is the user's thread: init_ (e.g. flush-to-zero) holds only
  // while it runs tasks, and its floating-point environment is put back after.
  std::fenv_t caller_env;
  if (init_) {
    std::fegetenv(&caller_env);
    init_();
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = &fn;
    n_ = n;
    next_ = 0;
    busy_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_cv_.notify_all();
  RunTasks(0);
  std::unique_lock<std::mutex> lock(mu_);
  done_cv_.wait(lock, [&] { return busy_ == 0; });
  fn_ = nullptr;
  if (init_) std::fesetenv(&caller_env);
}

}  // namespace agnav
