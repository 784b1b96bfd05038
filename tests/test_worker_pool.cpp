// The worker pool runs as many threads as it was given, also more than the machine has cores (the
// byte-identity tests run 3 and 8 threads on two cores; oneTBB alone would leave the extra arena
// slots empty). Checked with a rendezvous: every item waits until all of them have started, which
// only completes when that many threads run at once. A pool short of threads fails at the timeout
// instead of hanging.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <set>
#include <thread>
#include <vector>

#include "util/worker_pool.h"

namespace tr {
namespace {

TEST(WorkerPool, RunsAsManyThreadsAsAskedForAtOnce) {
  for (int threads : {1, 2, 3, 8}) {
    SCOPED_TRACE(threads);
    WorkerPool pool(threads);
    std::atomic<int> started{0};
    std::atomic<int> at_timeout{0};  // items started when the first one gave up waiting
    std::vector<int> slot_of(static_cast<std::size_t>(threads), -1);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    pool.run([&] {
      pool.for_each(static_cast<std::size_t>(threads), [&](std::size_t i, int slot) {
        slot_of[i] = slot;
        started.fetch_add(1);
        while (started.load() < threads) {
          if (std::chrono::steady_clock::now() > deadline) {
            int none = 0;
            at_timeout.compare_exchange_strong(none, started.load());
            return;
          }
          std::this_thread::yield();
        }
      });
    });
    EXPECT_EQ(at_timeout.load(), 0) << "only " << at_timeout.load() << " of " << threads << " items ran at once";
    // Running at once, the items were on distinct threads, and so in distinct slots.
    const std::set<int> slots(slot_of.begin(), slot_of.end());
    EXPECT_EQ(slots.size(), static_cast<std::size_t>(threads));
    for (const int s : slots) {
      EXPECT_GE(s, 0);
      EXPECT_LT(s, threads);
    }
  }
}

}  // namespace
}  // namespace tr
