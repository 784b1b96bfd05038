// The frame, stage by stage:
//   1 instance cull   bounding sphere against the six frustum planes
//   2 vertex stage    parallel over vertex ranges (each vertex once)
//   3 primitive stage parallel over fixed chunks of triangles; each chunk bins into its own lists
//   4 raster stage    parallel over tiles, heaviest first; a tile replays chunk 0, 1, ... in order
//                     (3 and 4 deal their work with affinity: for_each_owned)
//   5 lines / points  wireframe edges and points, in submission order, after the triangles
// This file holds the API, stage 1 with the rest of the frame's preparation, the choice of the
// kind of frame, and stage 5; stages 2-4 are in frame/shared_frame.cpp. A frame with few triangles
// on several threads is banded instead (frame/banded_frame.cpp): each worker runs stages 2-4 for
// its own rows of tiles, sharing only the culling. Either way each tile sees the same triangles in
// the same order, so the bytes do not depend on the path. What the Renderer keeps from frame to
// frame is in frame/frame_state.h.
#include "renderer.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include <glm/gtc/matrix_inverse.hpp>

#include "frame/frame_state.h"
#include "pipeline/fixed_point.h"
#include "pipeline/lines.h"

namespace tr {
namespace {

// Frames smaller than this run on the calling thread: a task costs microseconds, and below about
// 128 x 128 pixels handing out the work costs more than it saves. (The console scene, 240 x 134
// with 5,856 triangles, is faster on two threads: 0.243 against 0.275 ms per frame.)
constexpr std::size_t kSmallFramePixels = 16'384;
constexpr std::size_t kSmallFrameTriangles = 20'000;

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
  // (A texture of no size, 0 x 0, stands for none; a negative side, or one side 0, is no image.)
  if (mat.texture && (mat.texture->width < 0 || mat.texture->height < 0 || (mat.texture->width == 0) != (mat.texture->height == 0))) {
    throw std::invalid_argument("a texture of model '" + model.source + "' is " + std::to_string(mat.texture->width) + " x " +
                                std::to_string(mat.texture->height) + ", no image");
  }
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

int Renderer::Impl::thread_count() const { return config.threads > 0 ? config.threads : hardware_threads(); }

RasterCounters Renderer::Impl::draw_tile(const FrameTarget& ft, const TileGrid& grid, int t, const BinRange* ranges,
                                         int range_count, int slot) {
  TileWork work{ft.target, grid.rect(t), draws.data(), ranges, range_count, ft.clear_color, true};
  work.scratch = tile_scratch[static_cast<std::size_t>(slot)].get();
  // Counted into a local and stored once: neighbouring tiles' counters share cache lines, and two
  // workers bumping them per triangle made the lines bounce between the cores.
  RasterCounters counters;
  raster(work, counters);
  tile_counters[t] = counters;
  ft.clean[t] = range_count == 0;
  return counters;
}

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

  const bool banded = parallel && frame_is_banded(total_tris, threads) &&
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

// The configuration is checked as the setters check it (the constructor had taken -5 threads as 0
// and a tile size of 48 until the first frame refused it).
Renderer::Renderer(const RendererConfig& config) : impl_(std::make_unique<Impl>()) {
  set_backend(config.backend);
  set_tile_size(config.tile_size);
  set_threads(config.threads);
}

Renderer::~Renderer() = default;

namespace {

// Settings whose enums hold no value of theirs (a cast from a number) are refused: the backends'
// dispatch on them differed, and so did the frames they drew.
void check_settings(const RenderSettings& s) {
  const auto refuse = [](const char* what, int value) {
    throw std::invalid_argument(std::string("render settings: ") + what + " " + std::to_string(value) + " is no value of its enum");
  };
  if (static_cast<unsigned>(s.shading) > static_cast<unsigned>(ShadingMode::Phong)) refuse("shading", int(s.shading));
  if (static_cast<unsigned>(s.primitives) > static_cast<unsigned>(PrimitiveMode::Points)) refuse("primitives", int(s.primitives));
  if (static_cast<unsigned>(s.cull) > static_cast<unsigned>(CullMode::None)) refuse("cull", int(s.cull));
}

}  // namespace

void Renderer::render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats* stats) {
  if (fb.width() < 1 || fb.height() < 1) throw std::invalid_argument("the framebuffer has no size (resize it first)");
  check_settings(settings);
  FrameStats local;
  impl_->render(scene, settings, fb, stats ? *stats = FrameStats{}, *stats : local);
}

void Renderer::set_backend(Backend b) {
  if (!parse_backend(backend_name(b))) throw std::invalid_argument("backend " + std::to_string(int(b)) + " is no Backend");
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
  // The pool first: when it cannot have its threads it throws as it was, and so does the config.
  impl_->pool.resize(threads > 0 ? threads : hardware_threads());
  impl_->config.threads = threads;
}

void Renderer::set_tile_size(int tile_size) {
  if (tile_size != 0) TileGrid(16, 16, tile_size);  // validates
  impl_->config.tile_size = tile_size;
}

Backend Renderer::backend() const { return impl_->config.backend; }
int Renderer::threads() const { return impl_->thread_count(); }

}  // namespace tr
