// The frame, stage by stage:
//   1 instance cull   bounding sphere against the six frustum planes
//   2 vertex stage    parallel over vertex ranges (each vertex once)
//   3 primitive stage parallel over fixed chunks of triangles; each chunk bins into its own lists
//   4 raster stage    parallel over tiles, heaviest first; a tile replays chunk 0, 1, ... in order
//                     (3 and 4 deal their work with affinity: for_each_owned)
//   5 lines / points  wireframe edges and points, in submission order, after the triangles
// A frame with few triangles on several threads is banded instead (kBandedMaxTriangleWork): each
// worker runs stages 2-4 for its own rows of tiles, sharing only the culling. Either way each tile
// sees the same triangles in the same order, so the bytes do not depend on the path.
// Buffers live in Impl and are reused frame to frame, so a steady-state frame does not allocate.
#include "renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <thread>

#include <glm/gtc/matrix_inverse.hpp>

#include "pipeline/band_rows.h"
#include "pipeline/fixed_point.h"
#include "pipeline/lines.h"
#include "pipeline/primitive_stage.h"
#include "pipeline/tile_bins.h"
#include "pipeline/tile_scratch.h"
#include "pipeline/vertex_stage.h"
#include "util/worker_pool.h"

namespace tr {
namespace {

// Frames smaller than this run on the calling thread: a task costs microseconds, and below about
// 128 x 128 pixels handing out the work costs more than it saves. (The console scene, 240 x 134
// with 5,856 triangles, is faster on two threads: 0.243 against 0.275 ms per frame.)
constexpr std::size_t kSmallFramePixels = 16'384;
constexpr std::size_t kSmallFrameTriangles = 20'000;
constexpr std::size_t kVertexBlock = 8192;

// Frames with few triangles on several threads are banded: the tile rows are dealt out to the
// workers (in turn, then by how the frame before went: BandRows) and each worker draws its band
// start to finish: every vertex (into its own buffer), then setup and binning of the triangles that
// reach its rows, then its tiles. Only the culling is shared: the triangles are cut into n slices
// (shares), each culled once, by whichever worker takes it, into a list per band of the triangles
// that reach that band's rows (cull_for_bands); a band sets up the triangles of its lists, share by
// share. So the vertex stage is repeated in every band, but apart from those short lists nothing
// one worker writes is read by another; in the shared pipeline, moving vertices and set-up
// triangles between the cores' caches cost more than the stages themselves (the primitive stage
// took as long on two threads as on one).
// Measured on 2 threads (Scene/ benchmark, avx512): banded against shared, spot-console 0.237 ->
// 0.183 ms, bunny-1080p 3.46 -> 2.80, spot-1080p 0.99 -> 0.87 (when every band still culled every
// triangle); culling shared against culling in every band, bunny-1080p 2.57 -> 2.34, spot-console
// 0.165 -> 0.162, spot-1080p 0.76 -> 0.75 (6 interleaved rounds). The repeated vertex stage is why
// banding is bounded: the 262k-triangle sphere draws in 5.58 ms banded and 5.66 shared, sphere-1m in
// 14.2 banded and 13.4 shared (4 interleaved rounds). Triangles x threads up to this:
constexpr std::size_t kBandedMaxTriangleWork = 1u << 18;  // 262,144: 131k triangles on 2 threads

using Clock = std::chrono::steady_clock;
double ms_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

struct InstanceWork {
  const ModelInstance* instance = nullptr;
  bool visible = false;
  VertexStageParams vertex;
  PrimitiveStageParams primitive;
  std::vector<uint16_t> draw_of_material;
  VertexBuffer vertices;
};

struct Chunk {
  int instance;
  std::size_t begin, end;
};

// One band of a banded frame: its own vertex results (per instance), bins and statistics.
struct Band {
  std::vector<VertexBuffer> vertices;
  ChunkBins bins;
  FrameStats stats;
  double start = 0, vertex_end = 0, primitive_end = 0, raster_end = 0;  // ms from the frame's start
  // What the cull pass of share b (the b-th slice of each instance's triangles) found to reach each
  // band: lists[instance * band_count + band] (cull_for_bands).
  std::vector<BandList> lists;
};

uint32_t to_byte(float v) { return static_cast<uint32_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

// The varyings an instance's vertices carry: uv where a material is textured, the normal (Phong)
// or the lighting factor (Gouraud), the world position for Phong's point lights; Flat lights each
// face from its world positions.
VaryingLayout varying_layout(bool any_texture, ShadingMode mode, bool point_lights) {
  VaryingLayout L;
  auto take = [&](int n) {
    const int8_t at = L.count;
    L.count = static_cast<int8_t>(L.count + n);
    return at;
  };
  if (any_texture) L.uv = take(2);
  if (mode == ShadingMode::Phong) L.normal = take(3);
  if (mode == ShadingMode::Gouraud) L.light = take(3);
  if (mode == ShadingMode::Phong && point_lights) L.world = take(3);
  L.world_positions = mode == ShadingMode::Flat;
  return L;
}

// The draw state of one material of `model` (the frame's lighting in `lighting`): its colour,
// its texture (refused when it holds fewer texels than its size) and where its planes are.
DrawState material_draw(const DrawState& lighting, const Material& mat, const Model& model, const VaryingLayout& L,
                        ShadingMode mode, bool perspective, bool bilinear) {
  DrawState ds = lighting;
  ds.mode = mode;
  ds.perspective = perspective;
  ds.bilinear = bilinear;
  ds.textured = mat.texture != nullptr && mat.texture->width > 0 && mat.texture->height > 0;
  if (ds.textured && mat.texture->texels.size() < std::size_t(mat.texture->width) * std::size_t(mat.texture->height)) {
    throw std::invalid_argument("a texture of model '" + model.source + "' is " + std::to_string(mat.texture->width) +
                                " x " + std::to_string(mat.texture->height) + " but holds " +
                                std::to_string(mat.texture->texels.size()) + " texels");
  }
  if (ds.textured) {
    ds.texels = mat.texture->texels.data();
    ds.tex_w = mat.texture->width;
    ds.tex_h = mat.texture->height;
    ds.tex_wf = static_cast<float>(ds.tex_w);
    ds.tex_hf = static_cast<float>(ds.tex_h);
  }
  for (int c = 0; c < 3; ++c) ds.base[c] = mat.diffuse[c];
  ds.base_packed = pack_rgba(to_byte(mat.diffuse.x), to_byte(mat.diffuse.y), to_byte(mat.diffuse.z));
  ds.uv_plane = L.uv;
  ds.normal_plane = L.normal;
  ds.light_plane = mode == ShadingMode::Flat ? L.count : L.light;
  ds.world_plane = L.world;
  ds.plane_count = static_cast<int8_t>(L.count + (mode == ShadingMode::Flat ? 1 : 0));
  return ds;
}

void fill_lighting(const Lights& lights, DrawState& ds) {
  if (lights.directional.size() > static_cast<std::size_t>(kMaxLights) ||
      lights.point.size() > static_cast<std::size_t>(kMaxLights)) {
    throw std::invalid_argument("at most " + std::to_string(kMaxLights) + " directional and " +
                                std::to_string(kMaxLights) + " point lights are supported");
  }
  for (int c = 0; c < 3; ++c) ds.ambient[c] = lights.ambient[c];
  ds.dir_count = static_cast<int32_t>(lights.directional.size());
  for (int i = 0; i < ds.dir_count; ++i) {
    const DirectionalLight& l = lights.directional[i];
    const float len = glm::length(l.direction);
    const glm::vec3 d = len > 0.0f ? l.direction / len : glm::vec3(0.0f);
    for (int c = 0; c < 3; ++c) {
      ds.dir[i][c] = d[c];
      ds.dir_scale[i][c] = l.intensity * l.color[c];
    }
  }
  ds.point_count = static_cast<int32_t>(lights.point.size());
  for (int i = 0; i < ds.point_count; ++i) {
    const PointLight& l = lights.point[i];
    for (int c = 0; c < 3; ++c) {
      ds.point_pos[i][c] = l.position[c];
      ds.point_scale[i][c] = l.intensity * l.color[c];
    }
  }
}

// The machine's hardware threads, asked once: glibc answers std::thread::hardware_concurrency() by
// reading /sys/devices/system/cpu/online (three system calls, 6.3 us each time on this VM), and a
// frame asked it four or five times, about a seventh of the console frame on two threads.
int hardware_threads() {
  static const int n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return n;
}

bool sphere_outside(const std::array<glm::vec4, 6>& planes, const BoundingSphere& s) {
  for (const glm::vec4& p : planes) {
    if (glm::dot(glm::vec3(p), s.center) + p.w < -s.radius) return true;
  }
  return false;
}

}  // namespace

struct Renderer::Impl {
  RendererConfig config;
  RasterTileFn raster = raster_tile_scalar;
  VertexKernels vertex_kernels;
  SetupQuadFn setup_quad = nullptr;
  BandCullFn band_cull = nullptr;
  WorkerPool pool{1};

  std::vector<InstanceWork> instances;
  std::vector<DrawState> draws;
  DrawState lighting;
  std::vector<Chunk> chunks;
  std::vector<ChunkBins> bins;
  // An unbanded frame's chunks and tiles are dealt with affinity (WorkerPool::for_each_owned).
  // Why: the primitive stage writes each chunk's set-up triangles into the chunk's arena, which the
  // raster's tiles read. Dealt freely, chunks and tiles went to either worker, so a worker's setup
  // wrote lines that the other core had read in the frame before; in the VM's slower phase (a
  // cache line 3-4x slower between the vCPUs) those writes made the primitive stage scale 1.6x
  // instead of 2x. With each worker keeping its share of the chunks and drawing the tiles whose
  // triangles it set up most of, interleaved in that phase: sphere-1m on two threads 9.16 -> 7.99
  // ms on avx512 (primitive stage 5.36 -> 4.57), 10.40 -> 9.21 on avx2; the 262,144-triangle
  // sphere 3.41 -> 2.84; quads-64 (one chunk) +0.6-1.9%; in the fast phase sphere-1m 8.14 against
  // 8.10. (The vertex stage dealt the same way gained nothing.)
  // The claims (room for the chunks and the tiles), the slot that set up each chunk, each slot's
  // bin entries per tile (slot-major), and the slot each tile is dealt to.
  WorkClaims claims;
  std::vector<int> chunk_slot, tile_owner;
  std::vector<uint32_t> slot_weight;
  std::vector<FrameStats> chunk_stats;
  std::vector<std::vector<LineSegment>> chunk_lines;
  std::vector<uint32_t> tile_order, tile_weight;
  std::vector<RasterCounters> tile_counters;
  std::vector<std::vector<BinRange>> thread_ranges;  // per pool slot: the tile being rastered's bins
  std::vector<TileScratch> tile_scratch;              // per pool slot: deferred shading's buffer
  std::vector<Band> bands;
  BandRows band_rows;  // which band draws each tile row
  // The most bin entries and arena bytes a band of a banded frame can need, whichever rows it is
  // dealt (see the end of render_banded); every band keeps room for that much.
  std::size_t banded_entries = 0, banded_arena = 0;
  // Per share of a banded frame's cull pass: the number of the last banded frame whose cull of that
  // share is done (frames are numbered from 1, so nothing needs clearing between frames).
  std::unique_ptr<std::atomic<uint64_t>[]> share_culled;
  std::size_t share_capacity = 0;
  uint64_t banded_frames = 0;

  int thread_count() const { return config.threads > 0 ? config.threads : hardware_threads(); }

  void reset_pool() { pool.resize(thread_count()); }

  // One TileScratch per pool slot, every one allocated before the tile pass (which slots a frame
  // uses is up to the scheduler, and a steady-state frame must not allocate).
  void ensure_tile_scratch() {
    if (tile_scratch.size() < static_cast<std::size_t>(thread_count())) tile_scratch.resize(static_cast<std::size_t>(thread_count()));
    for (TileScratch& s : tile_scratch) s.get();
  }

  template <class F>
  void run(bool parallel, F&& f) {
    if (parallel) pool.run(f);
    else f();
  }

  int tile_size(int width, int height) const;
  void prepare(const Scene& scene, const RenderSettings& settings, const Framebuffer& fb, FrameStats& stats);
  void render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats& stats);
  // The pipeline of renderer.cpp's header: stages over the whole frame, each spread over the pool.
  void render_shared(const Scene& scene, const TileGrid& grid, Framebuffer& fb, bool parallel, std::size_t total_tris,
                     FrameStats& stats);
  // Banded frames (see kBandedMaxTriangleWork): each worker draws its own rows start to finish.
  void render_banded(const Scene& scene, const TileGrid& grid, Framebuffer& fb, int band_count, std::size_t total_tris,
                     StageTimes& times);
};

int Renderer::Impl::tile_size(int width, int height) const {
  if (config.tile_size > 0) return config.tile_size;
  // Many more tiles than threads (for balance), but no smaller than needed: 64 at 1080p, 32 at
  // console sizes.
  const int want = 16 * thread_count();
  int size = 64;
  while (size > 16 && ((width + size - 1) / size) * ((height + size - 1) / size) < want) size /= 2;
  return size;
}

int Renderer::tile_size_for(int width, int height) const { return impl_->tile_size(width, height); }

void Renderer::Impl::prepare(const Scene& scene, const RenderSettings& settings, const Framebuffer& fb,
                             FrameStats& stats) {
  const Camera& cam = scene.camera;
  const bool perspective = cam.projection_kind() == Projection::Perspective;
  const Viewport vp{fb.width(), fb.height()};
  const GuardBand guard = guard_band_for(fb.width(), fb.height());
  const auto& planes = cam.frustum_planes();

  lighting = DrawState{};
  fill_lighting(scene.lights, lighting);
  const bool point_lights = lighting.point_count > 0;
  const ShadingMode mode = settings.shading;

  instances.resize(scene.instances.size());
  draws.clear();
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    const ModelInstance& inst = scene.instances[i];
    InstanceWork& w = instances[i];
    w.instance = &inst;
    w.visible = false;
    if (!inst.model || inst.model->mesh.triangle_count() == 0) continue;
    const Model& model = *inst.model;
    const std::size_t tris = model.mesh.triangle_count();
    if (sphere_outside(planes, inst.world_bounds())) {
      stats.triangles_submitted += tris;
      stats.culled_instance += tris;
      continue;
    }
    // What load_obj always gives and a model built by hand may lack: without it a triangle's draw,
    // or a texel, would be read out of bounds.
    if (!inst.material_override && model.materials.empty()) {
      throw std::invalid_argument("model '" + model.source + "' has no materials (it needs at least one)");
    }
    w.visible = true;

    // Varyings this instance needs, and one DrawState per material.
    const std::size_t material_count = inst.material_override ? 1 : model.materials.size();
    auto material = [&](std::size_t m) -> const Material& {
      return inst.material_override ? *inst.material_override : model.materials[m];
    };
    bool any_texture = false;
    for (std::size_t m = 0; m < material_count; ++m) any_texture |= material(m).texture != nullptr;
    const VaryingLayout L = varying_layout(any_texture, mode, point_lights);

    if (draws.size() + material_count > 65535) throw std::invalid_argument("too many draws in one frame");
    w.draw_of_material.resize(material_count);
    for (std::size_t m = 0; m < material_count; ++m) {
      w.draw_of_material[m] = static_cast<uint16_t>(draws.size());
      draws.push_back(material_draw(lighting, material(m), model, L, mode, perspective, settings.bilinear));
    }

    const glm::mat4 model_matrix = inst.transform.matrix();
    // A transform with a negative determinant (an odd number of negative scales) turns the mesh
    // inside out: its triangles wind the other way on screen, so the faces culled as back faces are
    // the front ones unless the cull mode is swapped, and a face normal from the edges points in.
    const bool mirrored = glm::determinant(glm::mat3(model_matrix)) < 0.0f;
    w.vertex.xf.model = model_matrix;
    w.vertex.xf.mvp = cam.view_projection() * model_matrix;
    w.vertex.xf.normal = glm::inverseTranspose(glm::mat3(model_matrix));
    w.vertex.layout = L;
    w.vertex.viewport = vp;
    w.vertex.guard = guard;
    w.vertex.perspective = perspective;
    w.vertex.lighting = &lighting;
    w.vertex.point_lights = point_lights;
    w.vertex.wide = vertex_kernels;
    w.vertices.resize(model.mesh.vertex_count(), L);

    PrimitiveStageParams& pp = w.primitive;
    pp.mesh = &model.mesh;
    pp.mvp = w.vertex.xf.mvp;
    pp.vertices = &w.vertices;
    pp.layout = L;
    pp.setup.viewport = vp;
    pp.setup.cull = !mirrored ? settings.cull
                    : settings.cull == CullMode::Back  ? CullMode::Front
                    : settings.cull == CullMode::Front ? CullMode::Back
                                                       : CullMode::None;
    pp.mirrored = mirrored;
    pp.setup.perspective = perspective;
    pp.setup_quad = setup_quad;
    pp.band_cull = band_cull;
    pp.setup.varying_count = L.count;
    pp.guard = guard;
    pp.draw_of_material = w.draw_of_material.data();
    pp.material_count = static_cast<uint16_t>(material_count);
    pp.flat_lighting = mode == ShadingMode::Flat ? &lighting : nullptr;
    pp.point_lights = point_lights;
    pp.wireframe = settings.primitives == PrimitiveMode::Wireframe;
  }
}

void Renderer::Impl::render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats& stats) {
  const Clock::time_point start = Clock::now();
  prepare(scene, settings, fb, stats);
  stats.stages.prepare = ms_between(start, Clock::now());
  const int threads = thread_count();

  std::size_t total_tris = 0;
  for (const InstanceWork& w : instances) {
    if (!w.visible) continue;
    total_tris += w.instance->model->mesh.triangle_count();
  }
  const std::size_t pixels = static_cast<std::size_t>(fb.width()) * fb.height();
  const bool parallel = threads > 1 && (pixels >= kSmallFramePixels || total_tris >= kSmallFrameTriangles);

  const TileGrid grid(fb.width(), fb.height(), tile_size(fb.width(), fb.height()));
  for (InstanceWork& w : instances) w.primitive.grid = &grid;

  const bool banded = parallel && total_tris * static_cast<std::size_t>(threads) <= kBandedMaxTriangleWork &&
                      settings.primitives == PrimitiveMode::Triangles && grid.tiles_y >= threads;
  stats.threads = parallel ? threads : 1;
  stats.banded = banded;
  if (banded) {
    render_banded(scene, grid, fb, threads, total_tris, stats.stages);
    for (std::size_t b = 0; b < static_cast<std::size_t>(threads); ++b) stats.add_geometry(bands[b].stats);
  } else {
    render_shared(scene, grid, fb, parallel, total_tris, stats);
  }

  for (const RasterCounters& c : tile_counters) {
    stats.pixels_covered += c.pixels_covered;
    stats.pixels_shaded += c.pixels_shaded;
  }

  // 5: wireframe edges and points, serially in submission order (the same for every backend).
  const Clock::time_point lines_start = Clock::now();
  if (settings.primitives == PrimitiveMode::Wireframe) {
    for (std::size_t c = 0; c < chunks.size(); ++c)
      for (const LineSegment& l : chunk_lines[c]) stats.pixels_shaded += draw_line_fixed(fb, l.x0, l.y0, l.x1, l.y1, settings.line_color);
  } else if (settings.primitives == PrimitiveMode::Points) {
    for (const InstanceWork& w : instances) {
      if (!w.visible) continue;
      for (std::size_t v = 0; v < w.vertices.size(); ++v) {
        if ((w.vertices.outcode[v] & (kOutView | kVertexInvalid)) != 0) continue;
        const ProjectedVertex& p = w.vertices.screen[v];
        draw_point(fb, p.x >> kSubpixelBits, p.y >> kSubpixelBits, settings.line_color);
      }
    }
  }
  if (settings.primitives != PrimitiveMode::Triangles) stats.stages.lines = ms_between(lines_start, Clock::now());
}

void Renderer::Impl::render_shared(const Scene& scene, const TileGrid& grid, Framebuffer& fb, bool parallel,
                                   std::size_t total_tris, FrameStats& stats) {
  const int threads = thread_count();
  // Fixed chunks of triangles. Their size only affects balance, never the image.
  const std::size_t chunk_tris = std::clamp<std::size_t>(total_tris / (static_cast<std::size_t>(threads) * 16), 1024, 16384);
  chunks.clear();
  for (std::size_t i = 0; i < instances.size(); ++i) {
    if (!instances[i].visible) continue;
    const std::size_t n = instances[i].instance->model->mesh.triangle_count();
    for (std::size_t b = 0; b < n; b += chunk_tris) chunks.push_back({static_cast<int>(i), b, std::min(n, b + chunk_tris)});
  }
  if (bins.size() < chunks.size()) bins.resize(chunks.size());
  chunk_stats.assign(chunks.size(), FrameStats{});
  if (chunk_lines.size() < chunks.size()) chunk_lines.resize(chunks.size());
  // Reserved up front (one slot per pool thread) so the tile pass never allocates.
  thread_ranges.resize(static_cast<std::size_t>(threads));
  for (std::vector<BinRange>& r : thread_ranges) r.reserve(chunks.size());
  ensure_tile_scratch();

  const int tiles = grid.count();
  claims.reserve(std::max(chunks.size(), static_cast<std::size_t>(tiles)));
  chunk_slot.assign(chunks.size(), 0);
  tile_owner.resize(static_cast<std::size_t>(tiles));
  slot_weight.resize(static_cast<std::size_t>(threads) * static_cast<std::size_t>(tiles));
  Clock::time_point stage_end[4];
  stage_end[0] = Clock::now();
  run(parallel, [&] {
    // 2: vertices
    auto vertex_blocks = [&](auto&& body) {
      for (InstanceWork& w : instances) {
        if (!w.visible) continue;
        const std::size_t n = w.instance->model->mesh.vertex_count();
        if (parallel && n > kVertexBlock) {  // (one block: no task to hand out)
          pool.for_each((n + kVertexBlock - 1) / kVertexBlock, [&](std::size_t b, int) {
            body(w, b * kVertexBlock, std::min(n, (b + 1) * kVertexBlock));
          });
        } else {
          body(w, 0, n);
        }
      }
    };
    vertex_blocks([](InstanceWork& w, std::size_t b, std::size_t e) {
      run_vertex_stage(w.instance->model->mesh, w.vertex, b, e, w.vertices);
    });
    stage_end[1] = Clock::now();

    // 3: primitives, each chunk into its own bins
    auto do_chunk = [&](std::size_t c) {
      const Chunk& ch = chunks[c];
      bins[c].reset(tiles, ch.end - ch.begin);
      chunk_lines[c].clear();
      FrameStats local;  // (chunk_stats[c] shares cache lines with its neighbours, see do_tile)
      PrimitiveOutput out{&bins[c], &chunk_lines[c], &local};
      run_primitive_stage(instances[ch.instance].primitive, ch.begin, ch.end, out);
      chunk_stats[c] = local;
      bins[c].finalize(tiles);
    };
    if (parallel) {
      // Worker s's own chunks are the s-th of T contiguous shares: a share of a mesh's triangles
      // mostly covers its own part of the frame, so its tiles' triangles are mostly its own.
      const std::size_t n = chunks.size(), shares = static_cast<std::size_t>(threads);
      pool.for_each_owned(
          n, [](std::size_t k) { return k; }, [&](std::size_t c) { return static_cast<int>(c * shares / n); }, claims,
          [&](std::size_t c, int slot) {
            do_chunk(c);
            chunk_slot[c] = slot;
          });
    } else {
      for (std::size_t c = 0; c < chunks.size(); ++c) do_chunk(c);
    }
    stage_end[2] = Clock::now();

    // 4: tiles, heaviest first so a big tile is not left for last
    // Each tile's bin entries, and (on several threads) those each worker set up.
    tile_weight.assign(tiles, 0);
    if (parallel) std::fill(slot_weight.begin(), slot_weight.end(), 0u);
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      uint32_t* by_slot = parallel ? &slot_weight[static_cast<std::size_t>(chunk_slot[c]) * static_cast<std::size_t>(tiles)] : nullptr;
      for (int t = 0; t < tiles; ++t) {
        const uint32_t entries = bins[c].count(t);
        tile_weight[t] += entries;
        if (by_slot) by_slot[t] += entries;
      }
    }
    if (parallel) {  // each tile to the worker that set up most of its bin entries
      for (int t = 0; t < tiles; ++t) {
        int best = t % threads;  // (an empty tile: dealt in turn)
        for (int k = 0; k < threads; ++k)
          if (slot_weight[static_cast<std::size_t>(k) * tiles + t] > slot_weight[static_cast<std::size_t>(best) * tiles + t]) best = k;
        tile_owner[t] = best;
      }
    }
    tile_order.resize(tiles);
    std::iota(tile_order.begin(), tile_order.end(), 0u);
    // (std::sort with the index as tie-break: a strict total order, and no temporary buffer.)
    std::sort(tile_order.begin(), tile_order.end(), [&](uint32_t a, uint32_t b) {
      return tile_weight[a] != tile_weight[b] ? tile_weight[a] > tile_weight[b] : a < b;
    });
    tile_counters.assign(tiles, RasterCounters{});
    const RasterTarget target{fb.renderer_color(), fb.renderer_depth(), fb.renderer_overdraw(), fb.stride()};
    std::vector<uint8_t>& clean = fb.clean_tiles(grid.tile_size, tiles, scene.clear_color);
    auto do_tile = [&](int t, int slot) {
      if (tile_weight[t] == 0 && clean[t]) return;  // already exactly the clear state
      std::vector<BinRange>& ranges = thread_ranges[static_cast<std::size_t>(slot)];
      ranges.clear();
      for (std::size_t c = 0; c < chunks.size(); ++c) {
        const BinRange r = bins[c].range(t);
        if (r.count) ranges.push_back(r);
      }
      TileWork work{target, grid.rect(t), draws.data(), ranges.data(), static_cast<int>(ranges.size()), scene.clear_color, true};
      work.scratch = tile_scratch[static_cast<std::size_t>(slot)].get();
      // Counted into a local and stored once: neighbouring tiles' counters share cache lines, and
      // two workers bumping them per triangle made the lines bounce between the cores.
      RasterCounters counters;
      raster(work, counters);
      tile_counters[t] = counters;
      clean[t] = ranges.empty();
    };
    if (parallel) {
      pool.for_each_owned(
          static_cast<std::size_t>(tiles), [&](std::size_t k) { return tile_order[k]; },
          [&](std::size_t t) { return tile_owner[t]; }, claims, [&](std::size_t t, int slot) { do_tile(static_cast<int>(t), slot); });
    } else {
      for (int i = 0; i < tiles; ++i) do_tile(static_cast<int>(tile_order[i]), 0);
    }
  });
  stage_end[3] = Clock::now();
  stats.stages.vertex = ms_between(stage_end[0], stage_end[1]);
  stats.stages.primitive = ms_between(stage_end[1], stage_end[2]);
  stats.stages.raster = ms_between(stage_end[2], stage_end[3]);
  for (const FrameStats& s : chunk_stats) stats.add_geometry(s);
}

void Renderer::Impl::render_banded(const Scene& scene, const TileGrid& grid, Framebuffer& fb, int band_count,
                                   std::size_t total_tris, StageTimes& times) {
  if (bands.size() < static_cast<std::size_t>(band_count)) bands.resize(static_cast<std::size_t>(band_count));
  const int tiles = grid.count();
  tile_counters.assign(tiles, RasterCounters{});
  const RasterTarget target{fb.renderer_color(), fb.renderer_depth(), fb.renderer_overdraw(), fb.stride()};
  std::vector<uint8_t>& clean = fb.clean_tiles(grid.tile_size, tiles, scene.clear_color);
  ensure_tile_scratch();
  // The lists have room for every triangle of their share before the workers start: a share,
  // once taken, must be finished (the other workers wait for it), so its pass may not throw.
  const std::size_t n = static_cast<std::size_t>(band_count);
  for (std::size_t s = 0; s < n; ++s) {
    bands[s].lists.resize(instances.size() * n);
    for (std::size_t i = 0; i < instances.size(); ++i) {
      const std::size_t tris = instances[i].visible ? instances[i].instance->model->mesh.triangle_count() : 0;
      for (std::size_t t = 0; t < n; ++t) bands[s].lists[i * n + t].make_room(tris * (s + 1) / n - tris * s / n);
    }
  }
  band_rows.deal(grid.tiles_y, band_count);
  const uint16_t* row_table = band_rows.table();
  if (share_capacity < n) {
    share_culled = std::make_unique<std::atomic<uint64_t>[]>(n);
    for (std::size_t s = 0; s < n; ++s) share_culled[s].store(0);
    share_capacity = n;
  }
  const uint64_t frame_number = ++banded_frames;
  std::atomic<std::size_t> next_share{0};
  const Clock::time_point frame_start = Clock::now();
  pool.run([&] {
    pool.for_each(n, [&](std::size_t b, int slot) {
      Band& band = bands[b];
      band.start = ms_between(frame_start, Clock::now());
      band.vertices.resize(instances.size());
      band.bins.reset(tiles, total_tris / n + 1);
      band.stats = FrameStats{};
      auto params = [&](std::size_t i) {
        PrimitiveStageParams pp = instances[i].primitive;
        pp.vertices = &band.vertices[i];
        pp.band = TileBand{static_cast<int>(b), band_count, row_table};
        return pp;
      };
      for (std::size_t i = 0; i < instances.size(); ++i) {
        const InstanceWork& w = instances[i];
        if (!w.visible) continue;
        const Mesh& mesh = w.instance->model->mesh;
        VertexBuffer& vb = band.vertices[i];
        vb.resize(mesh.vertex_count(), w.vertex.layout);
        run_vertex_stage(mesh, w.vertex, 0, mesh.vertex_count(), vb);
      }
      band.vertex_end = ms_between(frame_start, Clock::now());
      // The cull pass, share by share, whoever is free taking the next (so no worker waits for one
      // that has not started); then setup and binning of what each share listed for this band, in
      // share order, which is submission order, each share's list as soon as its cull is done. (A
      // worker takes shares only before it waits for any, and finishes each one it takes, so every
      // share it waits for is finished. Waiting for them all first cost bunny-1080p on 2 threads
      // a few percent: the worker ending its cull first idled until the other ended its own.)
      for (std::size_t s; (s = next_share.fetch_add(1)) < n;) {
        for (std::size_t i = 0; i < instances.size(); ++i) {
          BandList* lists = &bands[s].lists[i * n];
          for (std::size_t t = 0; t < n; ++t) lists[t].clear();
          if (!instances[i].visible) continue;
          const std::size_t tris = instances[i].instance->model->mesh.triangle_count();
          cull_for_bands(params(i), tris * s / n, tris * (s + 1) / n, lists, band.stats);
        }
        share_culled[s].store(frame_number, std::memory_order_release);
      }
      auto wait_for_share = [&](std::size_t s) {
        while (share_culled[s].load(std::memory_order_acquire) != frame_number) std::this_thread::yield();
      };
      wait_for_share(0);
      const Clock::time_point rows_start = Clock::now();
      PrimitiveOutput out{&band.bins, nullptr, &band.stats};
      for (std::size_t i = 0; i < instances.size(); ++i) {
        if (!instances[i].visible) continue;
        PrimitiveStageParams pp = params(i);
        for (std::size_t s = 0; s < n; ++s) {
          wait_for_share(s);
          const BandList& list = bands[s].lists[i * n + b];
          pp.listed = list.data();
          run_primitive_stage(pp, 0, list.size(), out);
        }
      }
      band.bins.finalize(tiles);
      band.primitive_end = ms_between(frame_start, Clock::now());
      for (int ty = 0; ty < grid.tiles_y; ++ty) {
        if (row_table[ty] != b) continue;
        uint64_t entries = 0, shaded = 0;
        int drawn = 0;
        for (int tx = 0; tx < grid.tiles_x; ++tx) {
          const int t = ty * grid.tiles_x + tx;
          const BinRange range = band.bins.range(t);
          if (range.count == 0 && clean[t]) continue;  // already exactly the clear state
          TileWork work{target, grid.rect(t), draws.data(), &range, range.count ? 1 : 0, scene.clear_color, true};
          work.scratch = tile_scratch[static_cast<std::size_t>(slot)].get();
          RasterCounters counters;
          raster(work, counters);
          tile_counters[t] = counters;
          clean[t] = range.count == 0;
          entries += range.count;
          shaded += counters.pixels_shaded;
          ++drawn;
        }
        band_rows.record(ty, entries, shaded, drawn);
      }
      const Clock::time_point rows_end = Clock::now();
      band.raster_end = ms_between(frame_start, rows_end);
      const std::chrono::duration<double> before = rows_start - frame_start, rows = rows_end - rows_start;
      band_rows.record_band(static_cast<int>(b), before.count(), rows.count());
    });
  });
  const Band* last = &bands[0];
  for (std::size_t b = 1; b < n; ++b)
    if (bands[b].raster_end > last->raster_end) last = &bands[b];
  times.band_start = last->start;
  times.vertex = last->vertex_end - last->start;
  times.primitive = last->primitive_end - last->vertex_end;
  times.raster = last->raster_end - last->primitive_end;
  // What this frame would need of one band dealt every row: all its bin entries (each belongs to
  // the band of its tile), and every triangle set up (each is counted by one band, the pieces of a
  // clipped one by band 0), plus four, as setup is handed room for a triangle (four, SetupQuad)
  // before it knows whether it keeps them. Neither depends on the deal, so frames already seen
  // never grow a band.
  std::size_t entries = 0, triangles = kQuadLanes;
  uint32_t bytes = 0;
  for (std::size_t b = 0; b < n; ++b) {
    entries += bands[b].bins.entry_count();
    triangles += bands[b].stats.screen_triangles;
  }
  for (const InstanceWork& w : instances) bytes = std::max(bytes, arena_triangle_bytes(w.primitive));
  const std::size_t arena = triangles * bytes;
  if (entries > banded_entries || arena > banded_arena) {  // (a frame that grew something already)
    banded_entries = std::max(banded_entries, entries);
    banded_arena = std::max(banded_arena, arena);
    for (Band& band : bands) band.bins.reserve(banded_entries, banded_arena);
  }
}

// The configuration is checked as the setters check it (the constructor had taken -5 threads as 0
// and a tile size of 48 until the first frame refused it).
Renderer::Renderer(const RendererConfig& config) : impl_(std::make_unique<Impl>()) {
  set_backend(config.backend);
  set_tile_size(config.tile_size);
  set_threads(config.threads);
}

Renderer::~Renderer() = default;

void Renderer::render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats* stats) {
  if (fb.width() < 1 || fb.height() < 1) throw std::invalid_argument("the framebuffer has no size (resize it first)");
  FrameStats local;
  impl_->render(scene, settings, fb, stats ? *stats = FrameStats{}, *stats : local);
}

void Renderer::set_backend(Backend b) {
  if (!backend_supported(b)) {
    throw std::invalid_argument(std::string("backend ") + backend_name(b) + " is not supported by this CPU");
  }
  impl_->config.backend = b;
  impl_->raster = backend_raster_fn(b);
  impl_->vertex_kernels = backend_vertex_kernels(b);
  impl_->setup_quad = backend_setup_quad(b);
  impl_->band_cull = backend_band_cull(b);
}

void Renderer::set_threads(int threads) {
  if (threads < 0 || threads > kMaxThreads) {
    throw std::invalid_argument("thread count " + std::to_string(threads) + " is outside 0 .. " + std::to_string(kMaxThreads));
  }
  impl_->config.threads = threads;
  impl_->reset_pool();
}

void Renderer::set_tile_size(int tile_size) {
  if (tile_size != 0) TileGrid(16, 16, tile_size);  // validates
  impl_->config.tile_size = tile_size;
}

Backend Renderer::backend() const { return impl_->config.backend; }
int Renderer::threads() const { return impl_->thread_count(); }

}  // namespace tr
