// The canonical scenes (SCENES.md) frame by frame, a raster-only fill-rate sweep, per-stage timings
// and the console presenter on the real spot-console frames. Families (for --benchmark_filter):
//   Scene/<scene>/<backend>/threads:<n>   whole frames, the model turning one degree per iteration
//                                         (counters band_start_ms, vertex_ms, primitive_ms, raster_ms:
//                                         FrameStats::stages)
//   SceneFullClear/<scene>/<best>/threads:2  the same frames with every tile cleared each frame, as a
//                                         freshly allocated target (Framebuffer::forget_clean_tiles)
//   Fillrate/<backend>/px:<area>          raster only, right triangles of that many pixels, unlit
//   FillrateShaded/<backend>/px:<area>    the same, textured and Phong-lit
//   Stage/vertex/<model>/<sse2|avx2>     (sse2: the vertex stage of every backend but avx2 and avx512)
//   Stage/setup_bin/<model>[/band:0of2][/quad[:avx512]]
//                                         (no suffix: the scalar setup; quad: four triangles at a time,
//                                         the avx2 backend's; quad:avx512 the avx512 backend's build of it)
//   Stage/raster/<model>/<backend>, Stage/cull_bands/<model>/<scalar|avx512> (two bands' cull pass)
//   Present/spot-console/...              ConsolePresenter::encode on rendered frames
//   Machine/cross_core_round_trip         the machine itself (bench_machine.cpp)
// Models and textures are loaded once (a static SceneBuilder) outside every timed region.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_inverse.hpp>

#include "backend.h"
#include "pipeline/clip.h"
#include "pipeline/fixed_point.h"
#include "pipeline/primitive_stage.h"
#include "pipeline/setup.h"
#include "pipeline/tile_bins.h"
#include "pipeline/tile_scratch.h"
#include "pipeline/vertex_stage.h"
#include "present/console_presenter.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/texture.h"

namespace tr {
namespace {

SceneBuilder& builder() {
  static SceneBuilder b;
  return b;
}

// ---------------------------------------------------------------------------------------------
// Scene/<scene>/<backend>/threads:<n>

// full_clear: forget which tiles are already clear before every frame, so every tile is rewritten
// (what a renderer without that bookkeeping, or a freshly allocated target, costs).
void scene_frames(benchmark::State& state, const SceneSpec* spec, Backend backend, int threads, bool full_clear) {
  Scene scene = builder().build(*spec, 0);
  const bool turns = !spec->fixed_view();  // quads-64 has no rotation
  Renderer renderer(RendererConfig{backend, threads, 0});
  RenderSettings settings;
  settings.shading = spec->shading;
  Framebuffer fb(spec->width, spec->height);
  FrameStats stats;
  renderer.render(scene, settings, fb, &stats);  // warm: buffers sized, pages touched
  int frame = 0;
  double triangles = 0, shaded = 0, drawn = 0, culled = 0, seconds = 0;
  StageTimes stages;  // summed over the frames
  for (auto _ : state) {
    if (turns) scene.instances[0].transform.rotation_deg.y = static_cast<float>(frame % 360);
    ++frame;
    if (full_clear) fb.forget_clean_tiles();
    const auto t0 = std::chrono::steady_clock::now();
    renderer.render(scene, settings, fb, &stats);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(fb.view().pixels);  // (const access: a mutable one would forget the clear tiles)
    triangles += double(stats.triangles_submitted);
    shaded += double(stats.pixels_shaded);
    drawn += double(stats.drawn);
    culled += double(stats.culled_backface + stats.culled_outside + stats.culled_instance);
    stages.band_start += stats.stages.band_start;
    stages.vertex += stats.stages.vertex;
    stages.primitive += stats.stages.primitive;
    stages.raster += stats.stages.raster;
  }
  using C = benchmark::Counter;
  state.counters["ms_per_frame"] = C(seconds * 1e3, C::kAvgIterations);
  state.counters["triangles/s"] = C(triangles, C::kIsRate);
  state.counters["pixels_shaded/s"] = C(shaded, C::kIsRate);
  state.counters["drawn"] = C(drawn, C::kAvgIterations);
  state.counters["culled"] = C(culled, C::kAvgIterations);
  // Where the frame's time goes (StageTimes: of the band that ended last in a banded frame).
  state.counters["band_start_ms"] = C(stages.band_start, C::kAvgIterations);
  state.counters["vertex_ms"] = C(stages.vertex, C::kAvgIterations);
  state.counters["primitive_ms"] = C(stages.primitive, C::kAvgIterations);
  state.counters["raster_ms"] = C(stages.raster, C::kAvgIterations);
}

// ---------------------------------------------------------------------------------------------
// Helpers shared by the raster-only benchmarks: set up and bin screen triangles once, then time
// only the backend's tile function over every tile that a frame of the renderer would draw: every
// tile with triangles, and the others only the first time (after that they hold the clear, and the
// renderer skips a tile that no triangle touches and that is still clear; see Framebuffer).

struct PreparedFrame {
  TileScratch scratch;
  TileGrid grid;
  ChunkBins bins;
  std::vector<DrawState> draws;
  Framebuffer fb;
  uint64_t triangles = 0;
  bool drawn = false;  // a frame has been drawn: the tiles without triangles are clear

  void raster(RasterTileFn fn, RasterCounters& counters) {
    const RasterTarget target{fb.color_row(0), fb.depth_row(0), nullptr, fb.stride()};
    for (int t = 0; t < grid.count(); ++t) {
      const BinRange range = bins.range(t);
      if (range.count == 0 && drawn) continue;
      TileWork work{target, grid.rect(t), draws.data(), &range, range.count ? 1 : 0, pack_rgba(25, 25, 25), true};
      work.scratch = scratch.get();  // as the renderer gives every thread
      fn(work, counters);
    }
    drawn = true;
  }
};

void raster_benchmark(benchmark::State& state, PreparedFrame& frame, Backend backend) {
  const RasterTileFn fn = backend_raster_fn(backend);
  RasterCounters warm;
  frame.raster(fn, warm);
  RasterCounters counters;
  for (auto _ : state) {
    frame.raster(fn, counters);
    benchmark::DoNotOptimize(frame.fb.view().pixels);
  }
  using C = benchmark::Counter;
  const double iters = double(state.iterations());
  state.counters["Mtris/s"] = C(double(frame.triangles) * iters * 1e-6, C::kIsRate);
  state.counters["Gpixels/s"] = C(double(counters.pixels_covered) * 1e-9, C::kIsRate);
  state.counters["shaded_Gpixels/s"] = C(double(counters.pixels_shaded) * 1e-9, C::kIsRate);
}

// ---------------------------------------------------------------------------------------------
// Fillrate/<backend>/px:<area>: right triangles with legs sqrt(2 * area) at random positions in a
// 1024 x 1024 frame (about 4 Mpixels per frame), random depth per triangle, unlit untextured.
// FillrateShaded/<backend>/px:<area>: the same triangles as the canonical scenes shade them: Phong
// with the canonical light, the SCENES.md checker texture (nearest), perspective-correct uv.
// The timed frame includes each tile's clear, as a real frame does.

constexpr int kFillSize = 1024;

void fill_canonical_lighting(DrawState& ds) {
  const glm::vec3 d = glm::normalize(glm::vec3(1.0f));
  for (int c = 0; c < 3; ++c) {
    ds.ambient[c] = 0.2f;
    ds.dir[0][c] = d[c];
    ds.dir_scale[0][c] = 0.8f;
  }
  ds.dir_count = 1;
}

PreparedFrame& fill_frame(int area, bool shaded) {
  static std::map<std::pair<int, bool>, std::unique_ptr<PreparedFrame>> frames;
  auto& f = frames[{area, shaded}];
  if (f) return *f;
  f = std::make_unique<PreparedFrame>();
  f->grid = TileGrid(kFillSize, kFillSize, 64);
  f->fb.resize(kFillSize, kFillSize);
  static const Texture checker = make_checker_texture();
  DrawState ds;
  ds.perspective = true;
  int varyings = 0;
  if (shaded) {
    ds.mode = ShadingMode::Phong;
    fill_canonical_lighting(ds);
    ds.textured = true;
    ds.texels = checker.texels.data();
    ds.tex_w = checker.width;
    ds.tex_h = checker.height;
    ds.tex_wf = static_cast<float>(ds.tex_w);
    ds.tex_hf = static_cast<float>(ds.tex_h);
    ds.uv_plane = 0;
    ds.normal_plane = 2;
    ds.plane_count = varyings = 5;  // u, v, nx, ny, nz
  } else {
    ds.mode = ShadingMode::Unlit;
    ds.base_packed = pack_rgba(200, 180, 150);
  }
  f->draws.push_back(ds);
  const double leg = std::sqrt(2.0 * area);
  const int32_t leg_fx = static_cast<int32_t>(std::lround(leg * kSubpixelOne));
  const int count = std::max(2000, 4'000'000 / area);
  std::mt19937 rng(area);
  std::uniform_int_distribution<int32_t> pos(0, (kFillSize - static_cast<int>(std::ceil(leg)) - 1) * kSubpixelOne);
  std::uniform_real_distribution<float> depth(0.1f, 1.0f), tilt(-0.5f, 0.5f);
  const uint32_t bytes = screen_triangle_bytes(varyings);
  f->bins.reset(f->grid.count());
  BinStats bs;
  for (int i = 0; i < count; ++i) {
    const int32_t x = pos(rng), y = pos(rng);
    const float z = depth(rng);
    SetupInput in;
    // Counter-clockwise in the image (y down): (x, y), (x, y + leg), (x + leg, y).
    in.v[0] = {x, y, z, z};
    in.v[1] = {x, y + leg_fx, z, z};
    in.v[2] = {x + leg_fx, y, z, z};
    // uv: the texture's 256 texels over 256 pixels; normals tilted differently at each corner.
    // (The unlit sweep draws nothing more from the generator, so its triangles stay as they were.)
    float var[3][5];
    for (int k = 0; k < 3; ++k) {
      in.var[k] = nullptr;
      if (!shaded) continue;
      var[k][0] = static_cast<float>(in.v[k].x) / (256.0f * kSubpixelOne);
      var[k][1] = static_cast<float>(in.v[k].y) / (256.0f * kSubpixelOne);
      var[k][2] = tilt(rng);
      var[k][3] = tilt(rng);
      var[k][4] = 1.0f;
      in.var[k] = var[k];
    }
    SetupParams sp;
    sp.viewport = {kFillSize, kFillSize};
    sp.cull = CullMode::None;
    sp.varying_count = varyings;
    ScreenTriangle* t = f->bins.reserve(bytes);
    if (setup_triangle(in, sp, t) != SetupResult::Ok) continue;
    f->bins.bin(*t, f->bins.commit(bytes), f->grid, bs);
    ++f->triangles;
  }
  f->bins.finalize(f->grid.count());
  return *f;
}

void fillrate(benchmark::State& state, Backend backend, int area, bool shaded) {
  raster_benchmark(state, fill_frame(area, shaded), backend);
}

// ---------------------------------------------------------------------------------------------
// Stage/...: one model at 1920 x 1080, frame 17, Phong, canonical lights, one thread.

struct StageSetup {
  const Model* model;
  Scene scene;
  VertexStageParams vertex;
  PrimitiveStageParams primitive;
  VertexBuffer vertices;
  uint16_t draw_of_material[1] = {0};
  PreparedFrame frame;
};

StageSetup& stage(const std::string& scene_name) {
  static std::map<std::string, std::unique_ptr<StageSetup>> stages;
  auto& s = stages[scene_name];
  if (s) return *s;
  s = std::make_unique<StageSetup>();
  const SceneSpec& spec = *find_scene(scene_name);
  s->scene = builder().build(spec, 17);
  const ModelInstance& inst = s->scene.instances[0];
  s->model = inst.model;
  const Mesh& mesh = s->model->mesh;
  const Material& mat = s->model->materials[0];
  const bool textured = mat.texture != nullptr;

  VaryingLayout L;
  if (textured) L.uv = 0;
  L.normal = textured ? 2 : 0;
  L.count = static_cast<int8_t>(L.normal + 3);
  const Viewport vp{spec.width, spec.height};
  const GuardBand guard = guard_band_for(spec.width, spec.height);
  const glm::mat4 model_matrix = inst.transform.matrix();
  s->vertex.xf.model = model_matrix;
  s->vertex.xf.mvp = s->scene.camera.view_projection() * model_matrix;
  s->vertex.xf.normal = glm::inverseTranspose(glm::mat3(model_matrix));
  s->vertex.layout = L;
  s->vertex.viewport = vp;
  s->vertex.guard = guard;
  s->vertex.perspective = true;
  s->vertices.resize(mesh.vertex_count(), L);

  DrawState ds;
  ds.mode = ShadingMode::Phong;
  ds.perspective = true;
  fill_canonical_lighting(ds);
  for (int c = 0; c < 3; ++c) ds.base[c] = mat.diffuse[c];
  if (textured) {
    ds.textured = true;
    ds.texels = mat.texture->texels.data();
    ds.tex_w = mat.texture->width;
    ds.tex_h = mat.texture->height;
    ds.tex_wf = static_cast<float>(ds.tex_w);
    ds.tex_hf = static_cast<float>(ds.tex_h);
  }
  ds.uv_plane = L.uv;
  ds.normal_plane = L.normal;
  ds.plane_count = L.count;
  s->frame.draws.push_back(ds);
  s->frame.grid = TileGrid(spec.width, spec.height, 64);
  s->frame.fb.resize(spec.width, spec.height);

  PrimitiveStageParams& pp = s->primitive;
  pp.mesh = &mesh;
  pp.vertices = &s->vertices;
  pp.layout = L;
  pp.setup.viewport = vp;
  pp.setup.cull = CullMode::Back;
  pp.setup.perspective = true;
  pp.setup.varying_count = L.count;
  pp.guard = guard;
  pp.draw_of_material = s->draw_of_material;
  pp.material_count = 1;
  pp.grid = &s->frame.grid;

  run_vertex_stage(mesh, s->vertex, 0, mesh.vertex_count(), s->vertices);
  FrameStats fs;
  std::vector<LineSegment> lines;
  PrimitiveOutput out{&s->frame.bins, &lines, &fs};
  s->frame.bins.reset(s->frame.grid.count());
  run_primitive_stage(pp, 0, mesh.triangle_count(), out);
  s->frame.bins.finalize(s->frame.grid.count());
  s->frame.triangles = fs.drawn;
  return *s;
}

// loops: the vertex loops of that backend (scalar: the SSE2 ones every backend has).
void stage_vertex(benchmark::State& state, std::string scene_name, Backend loops) {
  StageSetup& s = stage(scene_name);
  const Mesh& mesh = s.model->mesh;
  VertexStageParams params = s.vertex;
  params.wide = backend_vertex_kernels(loops);
  for (auto _ : state) {
    run_vertex_stage(mesh, params, 0, mesh.vertex_count(), s.vertices);
    benchmark::DoNotOptimize(s.vertices.screen.data());
  }
  state.counters["Mverts/s"] =
      benchmark::Counter(double(mesh.vertex_count()) * double(state.iterations()) * 1e-6, benchmark::Counter::kIsRate);
}

// bands > 1: what the worker of band 0 does in a banded frame of that many bands: the cull pass of
// the first share (slice) of the triangles, then setup and binning of what every share listed for
// band 0 (the other shares' lists, made by the other workers, are made once beforehand).
// setup: Backend::Scalar for one triangle at a time (setup_triangle), else that backend's four-lane
// setup.
void stage_setup_bin(benchmark::State& state, std::string scene_name, int bands, Backend setup) {
  StageSetup& s = stage(scene_name);
  const Mesh& mesh = s.model->mesh;
  const std::size_t tris = mesh.triangle_count(), n = static_cast<std::size_t>(bands);
  ChunkBins bins;  // its own, so the raster benchmark's prepared bins stay as they are
  std::vector<LineSegment> lines;
  FrameStats fs;
  PrimitiveStageParams params = s.primitive;
  params.band = TileBand{0, bands};
  if (!backend_supported(setup)) {
    state.SkipWithError((std::string("this CPU has no ") + backend_name(setup)).c_str());
    return;
  }
  params.setup_quad = backend_setup_quad(setup);
  params.band_cull = backend_band_cull(setup);
  std::vector<BandList> lists(n * n);  // lists[share * n + band]
  for (std::size_t share = 1; share < n; ++share) {
    cull_for_bands(params, tris * share / n, tris * (share + 1) / n, &lists[share * n], fs);
  }
  for (auto _ : state) {
    fs = FrameStats{};
    PrimitiveOutput out{&bins, &lines, &fs};
    bins.reset(s.frame.grid.count());
    if (bands == 1) {
      run_primitive_stage(params, 0, tris, out);
    } else {
      for (std::size_t b = 0; b < n; ++b) lists[b].clear();
      cull_for_bands(params, 0, tris / n, &lists[0], fs);
      for (std::size_t share = 0; share < n; ++share) {
        params.listed = lists[share * n].data();
        run_primitive_stage(params, 0, lists[share * n].size(), out);
      }
    }
    bins.finalize(s.frame.grid.count());
    benchmark::DoNotOptimize(bins.count(0));
  }
  using C = benchmark::Counter;
  state.counters["Mtris/s"] = C(double(mesh.triangle_count()) * double(state.iterations()) * 1e-6, C::kIsRate);
  state.counters["drawn"] = double(fs.drawn);
  state.counters["bin_entries"] = double(fs.bin_entries);
}

// The cull pass of a banded frame on two bands, over all the model's triangles (both shares).
void stage_cull_bands(benchmark::State& state, std::string scene_name, Backend backend) {
  StageSetup& s = stage(scene_name);
  if (!backend_supported(backend)) {
    state.SkipWithError((std::string("this CPU has no ") + backend_name(backend)).c_str());
    return;
  }
  PrimitiveStageParams params = s.primitive;
  params.band = TileBand{0, 2};
  params.band_cull = backend_band_cull(backend);
  const std::size_t tris = s.model->mesh.triangle_count();
  BandList lists[2];
  FrameStats fs;
  for (auto _ : state) {
    fs = FrameStats{};
    for (BandList& l : lists) l.clear();
    cull_for_bands(params, 0, tris, lists, fs);
    benchmark::DoNotOptimize(lists[1].data());
  }
  using C = benchmark::Counter;
  state.counters["Mtris/s"] = C(double(tris) * double(state.iterations()) * 1e-6, C::kIsRate);
  state.counters["listed"] = double(lists[0].size() + lists[1].size());
}

void stage_raster(benchmark::State& state, std::string scene_name, Backend backend) {
  raster_benchmark(state, stage(scene_name).frame, backend);
}

// ---------------------------------------------------------------------------------------------
// Present/spot-console: the real spot-console frames, the model turning one degree per frame.

struct ConsoleFrames {
  int width = 0, height = 0;
  std::vector<std::vector<uint32_t>> frames;
  double naive_bytes = 0;  // per frame
  ImageView view(std::size_t i) const { return {frames[i % frames.size()].data(), width, height, width}; }
};

const ConsoleFrames& console_frames() {
  static const ConsoleFrames cf = [] {
    ConsoleFrames c;
    const SceneSpec& spec = *find_scene("spot-console");
    c.width = spec.width;
    c.height = spec.height;
    Renderer r(RendererConfig{best_backend(), 1, 0});
    RenderSettings st;
    st.shading = spec.shading;
    Framebuffer fb(spec.width, spec.height);
    Scene scene = builder().build(spec, 0);
    for (int f = 0; f < 360; ++f) {
      scene.instances[0].transform.rotation_deg.y = static_cast<float>(f);
      r.render(scene, st, fb);
      std::vector<uint32_t> px(static_cast<std::size_t>(c.width) * c.height);
      for (int y = 0; y < c.height; ++y) std::copy_n(fb.color_row(y), c.width, px.begin() + std::size_t(y) * c.width);
      c.frames.push_back(std::move(px));
    }
    ConsolePresenter naive;
    for (std::size_t f = 0; f < c.frames.size(); ++f) c.naive_bytes += double(naive.naive_encode(c.view(f)).size());
    c.naive_bytes /= double(c.frames.size());
    return c;
  }();
  return cf;
}

void present_spot_console(benchmark::State& state, ColorMode mode) {
  const ConsoleFrames& cf = console_frames();
  ConsolePresenter::Options opt;
  opt.color = mode;
  ConsolePresenter p(opt);
  std::size_t f = 0;
  p.encode(cf.view(cf.frames.size() - 1));  // the terminal shows the frame before the first one
  double bytes = 0, cells = 0;
  for (auto _ : state) {
    const std::string_view out = p.encode(cf.view(f++));
    benchmark::DoNotOptimize(out.data());
    bytes += double(out.size());
    cells += double(p.last_stats().cells_changed);
  }
  using C = benchmark::Counter;
  state.counters["bytes/frame"] = C(bytes, C::kAvgIterations);
  state.counters["cells_changed/frame"] = C(cells, C::kAvgIterations);
  state.counters["naive_bytes/frame"] = cf.naive_bytes;
  state.counters["bytes/s"] = C(bytes, C::kIsRate, C::kIs1000);
}

// ---------------------------------------------------------------------------------------------

std::vector<int> thread_counts() {
  const int all = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::set<int> s{1, 2, all};
  return {s.begin(), s.end()};
}

const bool registered = [] {
  const std::vector<Backend> backends = supported_backends();
  for (const SceneSpec& spec : canonical_scenes()) {
    for (Backend b : backends) {
      for (int t : thread_counts()) {
        benchmark::RegisterBenchmark(("Scene/" + spec.name + "/" + backend_name(b) + "/threads:" + std::to_string(t)).c_str(),
                                     scene_frames, &spec, b, t, false)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
      }
    }
    const Backend best = backends.back();
    benchmark::RegisterBenchmark(("SceneFullClear/" + spec.name + "/" + backend_name(best) + "/threads:2").c_str(),
                                 scene_frames, &spec, best, 2, true)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }
  for (Backend b : backends) {
    for (int area : {10, 25, 50, 100, 250, 500}) {
      for (const bool shaded : {false, true}) {
        benchmark::RegisterBenchmark((std::string(shaded ? "FillrateShaded/" : "Fillrate/") + backend_name(b) + "/px:" + std::to_string(area)).c_str(),
                                     fillrate, b, area, shaded)
            ->Unit(benchmark::kMillisecond);
      }
    }
  }
  for (const char* scene : {"bunny-1080p", "sphere-1m"}) {
    const std::string model = scene == std::string("sphere-1m") ? "sphere" : "bunny";
    benchmark::RegisterBenchmark(("Stage/vertex/" + model + "/sse2").c_str(), stage_vertex, std::string(scene), Backend::Scalar)
        ->Unit(benchmark::kMillisecond);
    if (backend_supported(Backend::Avx2)) {
      benchmark::RegisterBenchmark(("Stage/vertex/" + model + "/avx2").c_str(), stage_vertex, std::string(scene), Backend::Avx2)
          ->Unit(benchmark::kMillisecond);
    }
    for (Backend setup : {Backend::Scalar, Backend::Avx2, Backend::Avx512}) {
      const std::string suffix = setup == Backend::Scalar ? "" : setup == Backend::Avx2 ? "/quad" : "/quad:avx512";
      benchmark::RegisterBenchmark(("Stage/setup_bin/" + model + suffix).c_str(), stage_setup_bin, std::string(scene), 1, setup)
          ->Unit(benchmark::kMillisecond);
      if (model == "bunny") {  // banded on 2 threads (sphere-1m is not)
        benchmark::RegisterBenchmark(("Stage/setup_bin/" + model + "/band:0of2" + suffix).c_str(), stage_setup_bin,
                                     std::string(scene), 2, setup)
            ->Unit(benchmark::kMillisecond);
      }
    }
    for (Backend b : {Backend::Scalar, Backend::Avx512}) {
      if (!backend_supported(b)) continue;
      benchmark::RegisterBenchmark(("Stage/cull_bands/" + model + "/" + backend_name(b)).c_str(), stage_cull_bands,
                                   std::string(scene), b)
          ->Unit(benchmark::kMicrosecond);
    }
    for (Backend b : backends) {
      benchmark::RegisterBenchmark(("Stage/raster/" + model + "/" + backend_name(b)).c_str(), stage_raster,
                                   std::string(scene), b)
          ->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::RegisterBenchmark("Present/spot-console", present_spot_console, ColorMode::TrueColor)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("Present/spot-console/256", present_spot_console, ColorMode::Palette256)
      ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
}  // namespace tr
