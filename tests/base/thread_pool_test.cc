#include "base/thread_pool.h"

#include <atomic>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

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
// (the renderer sets FTZ/DAZ there; two renderers on one thread).
TEST(ThreadPoolTest, ThreadInitRunsOncePerThreadPerPool) {
  std::atomic<int> a_inits{0}, b_inits{0};
  ThreadPool a(1), b(1);  // the caller only
  a.SetThreadInit([&] { a_inits++; });
  b.SetThreadInit([&] { b_inits++; });
  for (int k = 0; k < 3; ++k) {
    a.ParallelFor(4, [](int, int) {});
    b.ParallelFor(4, [](int, int) {});
  }
  EXPECT_EQ(a_inits.load(), 1);
  EXPECT_EQ(b_inits.load(), 1);
  // With workers: the caller and each of the two workers exactly once, each
  // on its own thread (every worker takes part in every ParallelFor).
  std::mutex mu;
  std::vector<std::thread::id> inits;
  ThreadPool c(3);
  c.SetThreadInit([&] {
    std::lock_guard<std::mutex> lock(mu);
    inits.push_back(std::this_thread::get_id());
  });
  for (int k = 0; k < 5; ++k) c.ParallelFor(64, [](int, int) {});
  ASSERT_EQ(inits.size(), 3u);
  EXPECT_EQ(std::set<std::thread::id>(inits.begin(), inits.end()).size(), 3u);
}

}  // namespace
}  // namespace agnav
