// A steady-state frame allocates nothing: every per-frame buffer is sized on the first frames and
// reused. Counted with a replacement operator new that is active only inside the measured frames.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

// Not inlined: GCC 12 would otherwise see std::free() called on what `new` returned where a
// delete is inlined into a new-expression, and warn of a mismatch (-Wmismatched-new-delete) that
// is not one, as these replacements are the whole of both sides.
[[gnu::noinline]] void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace tr {
namespace {

TEST(SteadyState, FramesAllocateNothing) {
  SceneBuilder builder;
  for (const char* name : {"spot-1080p", "bunny-1080p", "spot-console"}) {
    SCOPED_TRACE(name);
    SceneSpec spec = *find_scene(name);
    if (spec.width > 960) spec.width /= 2, spec.height /= 2;
    for (int threads : {1, 2}) {
      Renderer renderer(RendererConfig{best_backend(), threads, 0});
      Framebuffer fb(spec.width, spec.height);
      RenderSettings settings;
      // The scenes are built outside the counted window (building a Scene is the caller's work).
      std::vector<Scene> scenes;
      for (int k = 0; k < 8; ++k) scenes.push_back(builder.build(spec, k * 45));
      // Warm-up over the same frames: buffers grow to the largest frame's needs once.
      for (const Scene& s : scenes) renderer.render(s, settings, fb);
      g_allocations = 0;
      g_counting = true;
      for (const Scene& s : scenes) renderer.render(s, settings, fb);
      g_counting = false;
      EXPECT_EQ(g_allocations.load(), 0) << threads << " threads";
    }
  }
}

}  // namespace
}  // namespace tr
