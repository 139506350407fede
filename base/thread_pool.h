// A fixed pool of worker threads for data-parallel loops (render tiles).
//
// ParallelFor(n, fn) calls fn(i, worker) for i in [0, n) across the workers
// and the calling thread, and returns when all are done. `worker` is in
// [0, threads()), so callers can keep per-worker scratch space.
//
// Thread safety: one ParallelFor at a time per pool (calls are serialised
// by an internal mutex).
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace agnav {

class ThreadPool {
 public:
  // `threads` >= 1 includes the calling thread; 0 = hardware concurrency.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  void ParallelFor(int n, const std::function<void(int index, int worker)>& fn);

  // Called once in every worker thread before it first runs work, e.g. to
  // set floating-point modes, and in the calling thread at every ParallelFor,
  // whose floating-point environment (MXCSR included) is saved before and
  // restored after: a render leaves no flush-to-zero behind in the user's
  // thread. Set before the first ParallelFor.
  void SetThreadInit(std::function<void()> init) { init_ = std::move(init); }

 private:
  void WorkerLoop(int worker);
  void RunTasks(int worker);

  std::vector<std::thread> workers_;
  std::mutex call_mu_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int, int)>* fn_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0};
  int generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  std::function<void()> init_;
};

}  // namespace agnav
