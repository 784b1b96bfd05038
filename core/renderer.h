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

struct RendererConfig {
  Backend backend = Backend::Scalar;
  int threads = 0;    // 0 = every core
  int tile_size = 0;  // 0 = chosen from the frame size and thread count
};

class Renderer {
 public:
  explicit Renderer(const RendererConfig& config = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders one frame. Throws std::invalid_argument for unusable settings (too many lights); bad
  // geometry never throws, it is dropped and counted in the statistics.
  void render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats* stats = nullptr);

  void set_backend(Backend b);  // throws std::invalid_argument when the CPU lacks it
  void set_threads(int threads);
  void set_tile_size(int tile_size);  // 0 = automatic

  Backend backend() const;
  int threads() const;
  int tile_size_for(int width, int height) const;  // what a frame of that size uses

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tr
