#pragma once
// The frame: runs the pipeline stages over a Scene into a Framebuffer, owns the worker threads and
// the per-frame buffers, and calls the chosen raster backend per tile.
#include <memory>

#include "backend.h"
#include "pipeline/draw_state.h"
#include "pipeline/frame_stats.h"
#include "pipeline/framebuffer.h"
#include "pipeline/setup.h"
#include "scene/scene.h"

namespace tr {

enum class PrimitiveMode { Triangles, Wireframe, Points };

struct RenderSettings {
  ShadingMode shading = ShadingMode::Phong;
  PrimitiveMode primitives = PrimitiveMode::Triangles;
  CullMode cull = CullMode::Back;
  bool bilinear = false;
  uint32_t line_color = pack_rgba(235, 235, 235);  // wireframe and points
};

// More worker threads than this are refused: each has its own scratch and stack, and thousands
// exhausted memory instead of giving an error.
inline constexpr int kMaxThreads = 256;

struct RendererConfig {
  // The best this CPU has (the program's --backend auto): every backend draws the same bytes, and
  // the scalar reference is 3-5 times slower than the SIMD ones. (It had been the default.)
  Backend backend = best_backend();
  int threads = 0;    // 0 = every core; at most kMaxThreads
  int tile_size = 0;  // 0 = chosen from the frame size and thread count; else 16, 32, 64 or 128
};

// A Renderer draws one frame at a time: render() is not to be called on one Renderer from two
// threads at once. Several Renderers may draw at once, the same const Scene too (a frame writes
// nothing of it). The models (ModelInstance::model) and textures a Scene points at are only
// borrowed: they must outlive the render() calls that draw them.
class Renderer {
 public:
  // Throws what the setters below throw for the configuration's values.
  explicit Renderer(const RendererConfig& config = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders one frame. Throws std::invalid_argument for what cannot be drawn: too many lights, a
  // framebuffer of no size, a model without materials, a texture with fewer texels than its size or
  // with a negative side or one side 0 (0 x 0 is no texture), settings whose shading, primitives or
  // cull is no value of its enum.
  // Bad geometry never throws: triangles with non-finite coordinates or an index past the vertices
  // are dropped and counted (dropped_invalid). An instance without a model draws nothing. An
  // instance whose transform mirrors it (negative determinant) is culled as its model faces, the
  // cull mode swapped for its reversed winding.
  void render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats* stats = nullptr);

  void set_backend(Backend b);  // throws std::invalid_argument when the CPU lacks it
  // Throws std::invalid_argument outside 0 .. kMaxThreads, and std::runtime_error, the Renderer
  // unchanged, when the system will not start that many threads (a process limit, ulimit -v).
  void set_threads(int threads);
  void set_tile_size(int tile_size);  // 0 = automatic; throws std::invalid_argument for other sizes

  Backend backend() const;
  int threads() const;
  int tile_size_for(int width, int height) const;  // what a frame of that size uses

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tr
