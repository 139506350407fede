#include "base/thread_pool.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <pmmintrin.h>
#include <xmmintrin.h>

#include "tests/test_util.h"

namespace agnav {
namespace {

TEST(ThreadPoolTest, EveryIndexRunsOnceOnAValidWorker) {
  ThreadPool pool(3);
  std::vector<std::atomic<int>> runs(1000);
  std::atomic<int> bad_worker{0};
  pool.ParallelFor(1000, [&](int i, int worker) {
    runs[i]++;
    if (worker < 0 || worker >= pool.threads()) bad_worker++;
  });
  for (auto& r : runs) EXPECT_EQ(r.load(), 1);
  EXPECT_EQ(bad_worker.load(), 0);
}

// Regression: the calling thread's "initialised" flag was one thread_local
// for all pools, so a thread using a second pool never ran that pool's init
// (the renderer sets FTZ/DAZ there; two renderers on one thread). The caller
// now runs init at every call (its float state is restored after, below);
// each worker runs it once.
TEST(ThreadPoolTest, ThreadInitRunsOnEveryCallerCallAndOncePerWorker) {
  std::atomic<int> a_inits{0}, b_inits{0};
  ThreadPool a(1), b(1);  // the caller only
  a.SetThreadInit([&] { a_inits++; });
  b.SetThreadInit([&] { b_inits++; });
  for (int k = 0; k < 3; ++k) {
    a.ParallelFor(4, [](int, int) {});
    b.ParallelFor(4, [](int, int) {});
  }
  EXPECT_EQ(a_inits.load(), 3);
  EXPECT_EQ(b_inits.load(), 3);
  // With workers: the caller 5 times, each of the two workers exactly once,
  // each on its own thread (every worker takes part in every ParallelFor).
  std::mutex mu;
  std::vector<std::thread::id> inits;
  ThreadPool c(3);
  c.SetThreadInit([&] {
    std::lock_guard<std::mutex> lock(mu);
    inits.push_back(std::this_thread::get_id());
  });
  for (int k = 0; k < 5; ++k) c.ParallelFor(64, [](int, int) {});
  ASSERT_EQ(inits.size(), 7u);
  EXPECT_EQ(std::set<std::thread::id>(inits.begin(), inits.end()).size(), 3u);
}

// Regression: the render pool's init left flush-to-zero and denormals-are-zero
// on in the thread that called it, so after one render the user's own
// arithmetic (numpy in the Python module) flushed 1e-310 to 0.
TEST(ThreadPoolTest, CallersFloatStateIsRestoredAfterEachCall) {
  const unsigned before = _mm_getcsr();
  ThreadPool pool(2);
  pool.SetThreadInit([] {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  });
  std::atomic<int> ftz_tasks{0};
  const std::thread::id caller = std::this_thread::get_id();
  std::atomic<int> caller_tasks{0};
  for (int k = 0; k < 3; ++k) {
    const int caller_before = caller_tasks.load();
    pool.ParallelFor(256, [&](int, int) {
      if (_MM_GET_FLUSH_ZERO_MODE() == _MM_FLUSH_ZERO_ON) ftz_tasks++;
      if (std::this_thread::get_id() == caller) {
        caller_tasks++;
        return;
      }
      // The workers wait (at most 5 s) until the caller has run a task of
      // this call too: otherwise two fast workers can take all 256 first.
      for (int i = 0; i < 5000 && caller_tasks.load() == caller_before; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    EXPECT_EQ(_mm_getcsr(), before) << "call " << k;
  }
  EXPECT_EQ(ftz_tasks.load(), 3 * 256);  // every task ran with the init's modes
  EXPECT_GE(caller_tasks.load(), 3);     // the caller ran tasks of each call
  volatile double tiny = 1e-310;
  EXPECT_NE(tiny * 1.0, 0.0);
}

}  // namespace
}  // namespace agnav
