// The machine, not tilerast: how long a cache line takes to go from one CPU to another and back.
//   Machine/cross_core_round_trip         two threads, pinned to the first two CPUs this process
//                                         may run on, hand an atomic back and forth
// Two-thread frames depend on it: on the 2-vCPU VM the README's figures come from, it was about
// 85-110 ns in some minutes and 280-450 ns in others, and sphere-1m's two-thread frame took about
// 8.7 and 9.8 ms with it (the performance log's "Session 16"). Run it beside two-thread benchmarks
// to tell which kind of minutes they were measured in.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdint>
#include <thread>

#include <pthread.h>
#include <sched.h>

namespace {

// The first two CPUs of this process's affinity mask, or false when it has fewer.
bool two_cpus(int& a, int& b) {
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return false;
  a = b = -1;
  for (int c = 0; c < CPU_SETSIZE && b < 0; ++c) {
    if (!CPU_ISSET(c, &allowed)) continue;
    (a < 0 ? a : b) = c;
  }
  return b >= 0;
}

bool pin_to(pthread_t thread, int cpu) {
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  return pthread_setaffinity_np(thread, sizeof one, &one) == 0;
}

void cross_core_round_trip(benchmark::State& state) {
  int cpu_a = 0, cpu_b = 0;
  if (!two_cpus(cpu_a, cpu_b)) {
    state.SkipWithError("needs two CPUs");
    return;
  }
  // Odd values are the pings, even ones the replies; 0 tells the partner to stop.
  alignas(64) std::atomic<uint64_t> line{2};
  std::thread partner([&] {
    pin_to(pthread_self(), cpu_b);
    for (uint64_t seen;;) {
      while (((seen = line.load(std::memory_order_acquire)) & 1) == 0) {
        if (seen == 0) return;
      }
      line.store(seen + 1, std::memory_order_release);
    }
  });
  cpu_set_t before;
  const bool restore = pthread_getaffinity_np(pthread_self(), sizeof before, &before) == 0;
  pin_to(pthread_self(), cpu_a);
  uint64_t value = 2;
  for (auto _ : state) {  // one round trip
    line.store(value + 1, std::memory_order_release);
    while (line.load(std::memory_order_acquire) != value + 2) {
    }
    value += 2;
  }
  line.store(0, std::memory_order_release);
  partner.join();
  if (restore) pthread_setaffinity_np(pthread_self(), sizeof before, &before);
  state.counters["cpu_a"] = cpu_a;
  state.counters["cpu_b"] = cpu_b;
}

const bool registered = [] {
  benchmark::RegisterBenchmark("Machine/cross_core_round_trip", cross_core_round_trip)
      ->Unit(benchmark::kNanosecond);
  return true;
}();

}  // namespace
