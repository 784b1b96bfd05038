#pragma once
// How the renderer spreads a stage over its threads: `for_each(n, body)` calls body(i, slot) for
// every i in [0, n), in any order, each i once, `slot` in [0, threads) naming the calling thread (for
// per-thread scratch). Items are handed out one at a time, so the order of the work list is the
// order work starts in (the tile pass lists its heaviest tiles first).
//
// Normally oneTBB, inside one task arena of the configured size. Built with TILERAST_STD_THREADS
// (the ThreadSanitizer preset), it forks plain std::threads instead: Debian's oneTBB library is not
// instrumented, so TSan cannot see its synchronization and would report its hand-offs as races;
// with std::thread and std::atomic every hand-off is visible, and a real race in the renderer's
// stages is reported as such. Both run the same bodies over the same items. `for_each_owned` deals
// the items with affinity instead: each thread first the ones it owns (the renderer keeps a
// worker on the same triangles and tiles frame after frame).
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#ifndef TILERAST_STD_THREADS
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>
#include <oneapi/tbb/task_arena.h>
#endif

namespace tr {

class WorkClaims;

class WorkerPool {
 public:
  explicit WorkerPool(int threads) { resize(threads); }
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // oneTBB lets all arenas together have one thread per core unless a tbb::global_control raises
  // that limit, and where several controls are alive the smallest holds. So a pool of more threads
  // than cores (asked for with --threads, or by the tests and `tilerast check` of thread counts)
  // does not hold a control of its own: the pools share one, set to the largest of them alive (a
  // 3-thread pool's control had held an 8-thread pool beside it to 3 threads, with a warning from
  // oneTBB). Without it the extra slots would stay empty.
  void resize(int threads);
  int threads() const { return threads_; }

  // Runs f() on the pool's threads (TBB: inside the arena, so stages use only its threads).
  template <class F>
  void run(F&& f) {
#ifndef TILERAST_STD_THREADS
    arena_.execute(f);
#else
    f();
#endif
  }

  // Inside run(): body(i, slot) for every i in [0, n).
  template <class Body>
  void for_each(std::size_t n, Body&& body) {
#ifndef TILERAST_STD_THREADS
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, 1),
        [&](const tbb::blocked_range<std::size_t>& r) {
          const int slot = tbb::this_task_arena::current_thread_index();
          for (std::size_t i = r.begin(); i < r.end(); ++i) body(i, slot);
        },
        tbb::simple_partitioner());
#else
    std::atomic<std::size_t> next{0};
    auto work = [&](int slot) {
      for (std::size_t i; (i = next.fetch_add(1)) < n;) body(i, slot);
    };
    std::vector<std::thread> helpers;
    for (int s = 1; s < threads_; ++s) helpers.emplace_back(work, s);
    work(0);
    for (std::thread& t : helpers) t.join();
#endif
  }

  // Inside run(): body(item, slot) once for every item order(0) ... order(n - 1), dealt with
  // affinity: each thread first takes the items owner(item) gives its slot, in that order, then any
  // that no thread has taken yet, from the last back (so that it meets the thread whose items it
  // takes instead of contending with it item by item). Items are claimed in `claims`, which must
  // have room for every item (ids below claims.size()).
  template <class Order, class Owner, class Body>
  void for_each_owned(std::size_t n, Order order, Owner owner, WorkClaims& claims, Body body);

 private:
  int threads_ = 1;
#ifndef TILERAST_STD_THREADS
  bool raises_limit_ = false;  // threads_ is above the machine's cores, and counted in the shared limit
  tbb::task_arena arena_;
#endif
};

// The claims of WorkerPool::for_each_owned: one word per item, stamped with a number that no
// earlier call used, so that they never need clearing between calls.
class WorkClaims {
 public:
  // Room for items [0, n); allocates only to grow (outside run(): it may throw).
  void reserve(std::size_t n) {
    if (n <= size_) return;
    words_ = std::make_unique<std::atomic<uint32_t>[]>(n);  // (value-initialized: no stamp)
    size_ = n;
    stamp_ = 0;
  }
  std::size_t size() const { return size_; }
  // A new stamp for a call (before its threads start).
  uint32_t next_stamp() {
    if (++stamp_ == 0) {  // (after 2^32 - 1 calls: every word back to 0, which is never a stamp)
      for (std::size_t i = 0; i < size_; ++i) words_[i].store(0, std::memory_order_relaxed);
      stamp_ = 1;
    }
    return stamp_;
  }
  // True for exactly one of the threads that claim `item` with the same stamp.
  bool claim(std::size_t item, uint32_t stamp) {
    return words_[item].load(std::memory_order_relaxed) != stamp && words_[item].exchange(stamp) != stamp;
  }

 private:
  std::unique_ptr<std::atomic<uint32_t>[]> words_;
  std::size_t size_ = 0;
  uint32_t stamp_ = 0;
};

template <class Order, class Owner, class Body>
void WorkerPool::for_each_owned(std::size_t n, Order order, Owner owner, WorkClaims& claims, Body body) {
  const uint32_t stamp = claims.next_stamp();
  for_each(static_cast<std::size_t>(threads_), [&](std::size_t, int slot) {
    auto take = [&](std::size_t item) {
      if (claims.claim(item, stamp)) body(item, slot);
    };
    for (std::size_t k = 0; k < n; ++k)
      if (owner(order(k)) == slot) take(order(k));
    for (std::size_t k = n; k-- > 0;) take(order(k));
  });
}

}  // namespace tr
