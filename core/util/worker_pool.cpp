#include "util/worker_pool.h"

#ifndef TILERAST_STD_THREADS
#include <memory>
#include <mutex>
#include <set>

#include <oneapi/tbb/global_control.h>
#endif

namespace tr {

#ifndef TILERAST_STD_THREADS
namespace {

// The one tbb::global_control the pools share (see WorkerPool::resize): the sizes of the pools above
// the machine's cores that are alive, and a control at the largest of them while there is one.
struct SharedLimit {
  std::mutex mutex;
  std::multiset<int> sizes;
  int value = 0;  // the control's limit, 0 for none
  std::unique_ptr<tbb::global_control> control;

  void update() {
    const int want = sizes.empty() ? 0 : *sizes.rbegin();
    if (want == value) return;
    // The new control is made before the old one goes: in between the smaller of the two holds,
    // never the machine's default below both.
    auto next = want ? std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                             static_cast<std::size_t>(want))
                     : nullptr;
    control = std::move(next);
    value = want;
  }
};

// Never destroyed: pools that are themselves static (a test's cache of renderers) are destroyed at
// exit in an order this cannot be sure to outlive.
SharedLimit& shared_limit() {
  static SharedLimit* limit = new SharedLimit;
  return *limit;
}

}  // namespace
#endif

void WorkerPool::resize(int threads) {
  const int n = threads < 1 ? 1 : threads;
#ifndef TILERAST_STD_THREADS
  arena_.terminate();
  {
    SharedLimit& limit = shared_limit();
    const std::lock_guard<std::mutex> lock(limit.mutex);
    if (raises_limit_) limit.sizes.erase(limit.sizes.find(threads_));
    raises_limit_ = n > tbb::info::default_concurrency();
    if (raises_limit_) limit.sizes.insert(n);
    limit.update();
  }
  threads_ = n;
  arena_.initialize(n);
#else
  threads_ = n;
#endif
}

WorkerPool::~WorkerPool() {
#ifndef TILERAST_STD_THREADS
  arena_.terminate();
  if (raises_limit_) {
    SharedLimit& limit = shared_limit();
    const std::lock_guard<std::mutex> lock(limit.mutex);
    limit.sizes.erase(limit.sizes.find(threads_));
    limit.update();
  }
#endif
}

}  // namespace tr
