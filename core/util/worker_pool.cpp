#include "util/worker_pool.h"

#ifndef TILERAST_STD_THREADS
#include <pthread.h>

#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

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

// Starts `count` threads of `stack` bytes of stack that wait until all have started, then lets
// them end and joins them: how many could run at once, and the error of the first that could not
// (0 if none failed). Each allocates, as a worker does: glibc gives a thread its own heap arena
// (64 MiB of address space each, up to 8 a core), which later threads reuse. (Threads that did not
// allocate passed under ulimit -v 400000 with 64 of them, and the first frame's workers then could
// not start: std::terminate in 3 of 3 runs.)
int try_threads(int count, std::size_t stack, int& error) {
  struct Gate {
    std::mutex mutex;
    std::condition_variable opened;
    bool open = false;
  } gate;
  auto wait = [](void* arg) -> void* {
    static void* volatile allocated;  // (volatile: the allocation is not optimised away)
    allocated = std::malloc(64);
    std::free(allocated);
    Gate& g = *static_cast<Gate*>(arg);
    std::unique_lock<std::mutex> lock(g.mutex);
    g.opened.wait(lock, [&] { return g.open; });
    return nullptr;
  };
  pthread_attr_t attr;
  ::pthread_attr_init(&attr);
  if (stack > 0) ::pthread_attr_setstacksize(&attr, stack);
  std::vector<pthread_t> started;
  started.reserve(static_cast<std::size_t>(count));
  error = 0;
  for (int i = 0; i < count; ++i) {
    pthread_t t;
    error = ::pthread_create(&t, &attr, wait, &gate);
    if (error != 0) break;
    started.push_back(t);
  }
  ::pthread_attr_destroy(&attr);
  {
    const std::lock_guard<std::mutex> lock(gate.mutex);
    gate.open = true;
  }
  gate.opened.notify_all();
  for (pthread_t t : started) ::pthread_join(t, nullptr);
  return static_cast<int>(started.size());
}

}  // namespace
#endif

void WorkerPool::resize(int threads) {
  const int n = threads < 1 ? 1 : threads;
#ifndef TILERAST_STD_THREADS
  if (n == threads_ && arena_.is_active()) return;
  // oneTBB starts its workers when work first needs them, some of them from its other workers: a
  // pthread_create that fails there (a limit on the user's processes, ulimit -v) throws where
  // nothing can catch it, and the process ended in std::terminate. So the threads are tried first,
  // here, with oneTBB's stack size, and a pool that could not have them all is refused with the
  // pool left as it was. (oneTBB's sleeping workers of earlier pools count against the same limit,
  // so at its very edge a pool it could have run may be refused.)
  if (n > 1) {
    int error = 0;
    const std::size_t stack = tbb::global_control::active_value(tbb::global_control::thread_stack_size);
    const int started = try_threads(n - 1, stack, error);
    if (started < n - 1) {
      throw std::runtime_error("cannot start " + std::to_string(n) + " threads: only " + std::to_string(started + 1) +
                               " could run at once (" + std::strerror(error) + ")");
    }
  }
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
