// How the frame cost grows with the work. Families (for --benchmark_filter):
//   Scaling/triangles/<backend>/threads:<n>/tris:<count>
//       SCENES.md's UV sphere (checker texture, canonical camera and light, Phong, 1920 x 1080) with
//       slices = 2k and rings = k for k = 16, 32, ..., 1024, i.e. 2 * slices * rings = 1,024 to
//       4,194,304 triangles; k = 512 is sphere-1m. The silhouette (and so the pixels shaded) is
//       the same for every count; only the triangles get smaller.
//   Scaling/pixels/<backend>/threads:<n>/<w>x<h>
//       spot (5,856 triangles, textured, Phong) from 240 x 134 to 3840 x 2160.
// Every frame turns the model one more degree about +Y, as in Scene/. Counters: ms_per_frame,
// ns_per_triangle (frame time / submitted triangles) or ns_per_pixel (frame time / w * h), and
// triangles/s or Mpixels/s. The spheres are built once each, on first use (the 4M one takes about
// a second and ~150 MB), outside every timed region.
#include <benchmark/benchmark.h>

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "backend.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/procedural.h"

namespace tr {
namespace {

constexpr int kSphereW = 1920, kSphereH = 1080;
constexpr double kMinTime = 0.3;  // seconds per repetition; the 4M frames still get a few iterations

const Model& sphere(int rings) {
  static std::map<int, std::unique_ptr<Model>> cache;
  auto& m = cache[rings];
  if (!m) {
    m = std::make_unique<Model>(make_uv_sphere(2 * rings, rings));
    normalize_placement(*m);  // already unit size; applied as for every scene
  }
  return *m;
}

SceneBuilder& builder() {
  static SceneBuilder b;
  return b;
}

// Times render() per frame with a steady clock (the worker threads' time is not on this thread's CPU clock).
struct FrameTimer {
  double seconds = 0, frames = 0, triangles = 0, shaded = 0, drawn = 0;

  void run(benchmark::State& state, Scene& scene, const RenderSettings& settings, Renderer& renderer,
           Framebuffer& fb) {
    FrameStats stats;
    renderer.render(scene, settings, fb, &stats);  // warm: buffers sized, pages touched
    int frame = 0;
    for (auto _ : state) {
      scene.instances[0].transform.rotation_deg.y = static_cast<float>(frame++ % 360);
      const auto t0 = std::chrono::steady_clock::now();
      renderer.render(scene, settings, fb, &stats);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      benchmark::DoNotOptimize(fb.view().pixels);  // (const access: a mutable one would forget the clear tiles)
      frames += 1;
      triangles += double(stats.triangles_submitted);
      shaded += double(stats.pixels_shaded);
      drawn += double(stats.drawn);
    }
  }
  void common_counters(benchmark::State& state) const {
    using C = benchmark::Counter;
    state.counters["ms_per_frame"] = C(seconds * 1e3, C::kAvgIterations);
    state.counters["drawn"] = C(drawn, C::kAvgIterations);
    state.counters["pixels_shaded"] = C(shaded, C::kAvgIterations);
  }
};

void scaling_triangles(benchmark::State& state, int rings, Backend backend, int threads) {
  const Model& model = sphere(rings);
  Scene scene;
  scene.camera = canonical_camera(kSphereW, kSphereH, Projection::Perspective);
  scene.lights = canonical_lights();
  ModelInstance inst;
  inst.model = &model;
  scene.instances.push_back(inst);
  Renderer renderer(RendererConfig{backend, threads, 0});
  RenderSettings settings;
  settings.shading = ShadingMode::Phong;
  Framebuffer fb(kSphereW, kSphereH);
  FrameTimer t;
  t.run(state, scene, settings, renderer, fb);
  t.common_counters(state);
  using C = benchmark::Counter;
  const double tris = double(model.mesh.triangle_count());
  state.counters["triangles"] = tris;
  state.counters["ns_per_triangle"] = C(t.seconds * 1e9 / tris, C::kAvgIterations);
  state.counters["triangles/s"] = t.seconds > 0 ? t.triangles / t.seconds : 0.0;
}

void scaling_pixels(benchmark::State& state, int w, int h, Backend backend, int threads) {
  SceneSpec spec = *find_scene("spot-1080p");
  spec.width = w;
  spec.height = h;
  Scene scene = builder().build(spec, 0);
  Renderer renderer(RendererConfig{backend, threads, 0});
  RenderSettings settings;
  settings.shading = spec.shading;
  Framebuffer fb(w, h);
  FrameTimer t;
  t.run(state, scene, settings, renderer, fb);
  t.common_counters(state);
  using C = benchmark::Counter;
  const double px = double(w) * double(h);
  state.counters["pixels"] = px;
  state.counters["ns_per_pixel"] = C(t.seconds * 1e9 / px, C::kAvgIterations);
  state.counters["Mpixels/s"] = t.seconds > 0 ? t.frames * px * 1e-6 / t.seconds : 0.0;
}

// The best backend on 1 and 2 threads, every other supported backend on 2.
std::vector<std::pair<Backend, int>> configs() {
  const Backend best = best_backend();
  std::vector<std::pair<Backend, int>> out{{best, 2}, {best, 1}};
  for (Backend b : supported_backends()) {
    if (b != best) out.push_back({b, 2});
  }
  return out;
}

std::string config_name(Backend b, int threads) {
  return std::string(backend_name(b)) + "/threads:" + std::to_string(threads);
}

const bool registered = [] {
  // rings 16 .. 1024 (slices 32 .. 2048): 1,024 .. 4,194,304 triangles. The 4M frames take a few
  // hundred ms, so with min_time 0.3 s they get only 2-3 iterations per repetition.
  for (int rings : {16, 32, 64, 128, 256, 512, 1024}) {
    const long long tris = 2LL * (2 * rings) * rings;
    for (auto [b, t] : configs()) {
      benchmark::RegisterBenchmark(
          ("Scaling/triangles/" + config_name(b, t) + "/tris:" + std::to_string(tris)).c_str(),
          scaling_triangles, rings, b, t)
          ->UseRealTime()
          ->MinTime(kMinTime)
          ->Unit(benchmark::kMillisecond);
    }
  }
  const std::pair<int, int> sizes[] = {{240, 134}, {480, 270}, {960, 540}, {1920, 1080}, {2560, 1440}, {3840, 2160}};
  for (auto [w, h] : sizes) {
    for (auto [b, t] : configs()) {
      benchmark::RegisterBenchmark(
          ("Scaling/pixels/" + config_name(b, t) + "/" + std::to_string(w) + "x" + std::to_string(h)).c_str(),
          scaling_pixels, w, h, b, t)
          ->UseRealTime()
          ->MinTime(kMinTime)
          ->Unit(benchmark::kMillisecond);
    }
  }
  return true;
}();

}  // namespace
}  // namespace tr
