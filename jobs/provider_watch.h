// The provider watch of a run: while its workers run, an outage of the
// provider (vlm/endpoint.h RequestGate) is shown (on the progress line)
// and kept in the run store's info, provider_outage (`agnav status` shows
// it), and cleared when the provider answers again. It is left in the
// store when the run ends waiting (exit 7), so status says since when.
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

class ProviderWatch {
 public:
  // "waiting for the provider since T (N probes)" while out, "" after.
  using Show = std::function<void(const std::string& text)>;
  // Watches `gate` (null: nothing to watch) four times a second until
  // Stop. REQUIRES: `store` outlives the watch.
  ProviderWatch(std::shared_ptr<vlm::RequestGate> gate, store::RunStore* store, Show show);
  ~ProviderWatch();  // Stop()
  ProviderWatch(const ProviderWatch&) = delete;
  ProviderWatch& operator=(const ProviderWatch&) = delete;

  // Ends the watch; what it last wrote stays in the store.
  void Stop();

 private:
  void Loop();

  std::shared_ptr<vlm::RequestGate> gate_;
  store::RunStore* store_;
  Show show_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;  // guarded by mu_
  std::thread thread_;
};

}  // namespace agnav::jobs
