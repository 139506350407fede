// The provider watch of a run: while its workers run, an outage of the
// provider (vlm/endpoint.h RequestGate) is shown (on the progress line, in
// place of its ETA) and kept in the run store's info, provider_outage
// (`agnav status` shows it), and cleared when the provider answers again.
// It is left in the store when the run ends waiting (exit 7), so status
// says since when. So are requests that wait long for their answers
// (kShowWaitingAfterS; a stall, before it is one), in requests_waiting:
// "16 requests waiting 2:40, oldest since T".
//
// Thread safety: made, stopped and destroyed on one thread; `show` is
// called on the watch's own thread.
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "store/run_store.h"
#include "vlm/endpoint.h"

namespace agnav::jobs {

// Requests in flight this long are shown as waiting.
inline constexpr double kShowWaitingAfterS = 30;

// What the watch shows: each part "" when there is nothing to say.
struct ProviderView {
  std::string paused;   // "paused: provider unavailable since T (N probes)"
  std::string waiting;  // "16 requests waiting 2:40, oldest since T"
};

// "16 requests waiting 2:40, oldest since T" for `state` (T: `oldest_wait_s`
// before now, UTC), or "" when none waits kShowWaitingAfterS.
std::string DescribeWaiting(const vlm::InFlightState& state);

class ProviderWatch {
 public:
  using Show = std::function<void(const ProviderView& view)>;
  // Watches `gate` (null: nothing to watch) four times a second until
  // Stop. REQUIRES: `store` outlives the watch.
  ProviderWatch(std::shared_ptr<vlm::RequestGate> gate, store::RunStore* store, Show show);
  ~ProviderWatch();  // Stop()
  ProviderWatch(const ProviderWatch&) = delete;
  ProviderWatch& operator=(const ProviderWatch&) = delete;

  // Ends the watch, with a last look at the gate; what it last wrote
  // stays in the store.
  void Stop();

 private:
  void Loop();
  void Poll();  // shows and stores what changed since the last Poll

  std::shared_ptr<vlm::RequestGate> gate_;
  store::RunStore* store_;
  Show show_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;  // guarded by mu_
  // What was shown last (the watch's thread, then Stop's).
  vlm::RequestGate::OutageState shown_;
  std::string shown_waiting_;
  std::thread thread_;
};

}  // namespace agnav::jobs
