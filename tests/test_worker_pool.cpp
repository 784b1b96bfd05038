// The worker pool runs as many threads as it was given, also more than the machine has cores (the
// byte-identity tests run 3 and 8 threads on two cores; oneTBB alone would leave the extra arena
// slots empty). Checked with a rendezvous: every item waits until all of them have started, which
// only completes when that many threads run at once. A pool short of threads fails at the timeout
// instead of hanging.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include "util/worker_pool.h"

namespace tr {
namespace {

// Runs `threads` items on the pool, each waiting until all have started (or the deadline passes):
// returns how many had started when the first gave up, 0 when all ran at once. Also expects the
// items, running at once, to have been on distinct threads, so in distinct slots.
int rendezvous_shortfall(WorkerPool& pool, int threads) {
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
  if (at_timeout.load() == 0) {
    const std::set<int> slots(slot_of.begin(), slot_of.end());
    EXPECT_EQ(slots.size(), static_cast<std::size_t>(threads));
    for (const int s : slots) {
      EXPECT_GE(s, 0);
      EXPECT_LT(s, threads);
    }
  }
  return at_timeout.load();
}

TEST(WorkerPool, RunsAsManyThreadsAsAskedForAtOnce) {
  for (int threads : {1, 2, 3, 8}) {
    SCOPED_TRACE(threads);
    WorkerPool pool(threads);
    const int shortfall = rendezvous_shortfall(pool, threads);
    EXPECT_EQ(shortfall, 0) << "only " << shortfall << " of " << threads << " items ran at once";
  }
}

// Pools of different sizes alive together, as in the byte-identity tests and `tilerast check`
// (renderers of 1, 2, 3 and 8 threads): each still runs all of its threads, whichever was made
// first, resized or destroyed. (oneTBB holds every arena to the smallest limit asked for: a 3-thread
// pool's had held an 8-thread pool beside it to 3 threads.)
TEST(WorkerPool, PoolsOfSeveralSizesEachRunAllTheirThreads) {
  auto expect_all = [](WorkerPool& pool, int threads, const char* when) {
    const int shortfall = rendezvous_shortfall(pool, threads);
    EXPECT_EQ(shortfall, 0) << when << ": only " << shortfall << " of " << threads << " items ran at once";
  };
  {
    WorkerPool eight(8), three(3), one(1);
    expect_all(eight, 8, "8 made before 3");
    expect_all(three, 3, "3 beside 8");
    three.resize(5);
    expect_all(eight, 8, "3 resized to 5");
    expect_all(three, 5, "5 beside 8");
  }
  {
    WorkerPool three(3);
    auto eight = std::make_unique<WorkerPool>(8);
    expect_all(*eight, 8, "8 made after 3");
    eight->resize(6);
    expect_all(*eight, 6, "8 resized to 6");
    eight.reset();
    expect_all(three, 3, "3 after 6 was destroyed");
  }
}

// for_each_owned runs every item exactly once whoever owns it (an owner that no thread has, or
// one thread owning everything, included), call after call with the same claims, and each thread
// takes what it owns before anything else.
TEST(WorkerPool, ForEachOwnedRunsEveryItemOnceAndOwnItemsFirst) {
  for (int threads : {1, 2, 3, 8}) {
    SCOPED_TRACE(threads);
    WorkerPool pool(threads);
    WorkClaims claims;
    constexpr std::size_t kItems = 600;
    claims.reserve(kItems);
    std::vector<uint32_t> order(kItems);
    for (std::size_t k = 0; k < kItems; ++k) order[k] = static_cast<uint32_t>((k * 7919) % kItems);  // a permutation
    for (int call = 0; call < 60; ++call) {
      const std::size_t n = kItems - static_cast<std::size_t>(call);  // fewer items than room, too
      auto owner = [&](std::size_t item) {
        switch (call % 3) {
          case 0: return static_cast<int>(item % static_cast<std::size_t>(threads));
          case 1: return 0;  // one thread owns everything
          default: return item % 5 == 0 ? threads + 1 : static_cast<int>(item * 13 % static_cast<std::size_t>(threads));
        }
      };
      std::vector<std::atomic<int>> runs(kItems);
      std::vector<std::vector<std::size_t>> taken(static_cast<std::size_t>(threads));  // per slot, in order
      pool.run([&] {
        pool.for_each_owned(
            n, [&](std::size_t k) { return order[k]; }, owner, claims,
            [&](std::size_t item, int slot) {
              runs[item].fetch_add(1);
              taken[static_cast<std::size_t>(slot)].push_back(item);
            });
      });
      for (std::size_t k = 0; k < kItems; ++k) {
        const std::size_t item = order[k];
        ASSERT_EQ(runs[item].load(), k < n ? 1 : 0) << "call " << call << ", item " << item;
      }
      // A thread's own items come first in what it took (it may have been given none of them if
      // others took them all first, but never one of theirs before one of its own).
      for (int slot = 0; slot < threads; ++slot) {
        bool others = false;
        for (const std::size_t item : taken[static_cast<std::size_t>(slot)]) {
          if (owner(item) != slot) others = true;
          else ASSERT_FALSE(others) << "call " << call << ": slot " << slot << " took another's item before its own " << item;
        }
      }
    }
  }
}

}  // namespace
}  // namespace tr
