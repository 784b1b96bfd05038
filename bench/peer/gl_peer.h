#pragma once
// Peer renderer for side-by-side comparisons: the canonical scenes drawn through OpenGL 3.3 core on
// Mesa's llvmpipe (EGL surfaceless, off-screen FBO), with shaders computing SCENES.md's shading.
// Only built when EGL and libOpenGL are found (bench/peer/CMakeLists.txt).
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/draw_state.h"
#include "pipeline/framebuffer.h"
#include "scene/scene.h"

namespace tr::peer {

// Sets LP_NUM_THREADS (llvmpipe's rasterizer thread count) and asks Mesa for its software
// rasterizer (LIBGL_ALWAYS_SOFTWARE, GALLIUM_DRIVER=llvmpipe unless already set). Must run before
// the first GlPeer::create in the process: llvmpipe reads the variables when the screen is made.
// threads <= 0 leaves LP_NUM_THREADS alone.
void configure_llvmpipe_env(int threads);

class GlPeer {
 public:
  // Creates the EGL display, a GL 3.3 core context and the shaders. Returns null (with *reason
  // filled) when EGL/GL is unusable or the renderer is not llvmpipe.
  static std::unique_ptr<GlPeer> create(std::string* reason);
  ~GlPeer();
  GlPeer(const GlPeer&) = delete;
  GlPeer& operator=(const GlPeer&) = delete;

  const std::string& renderer() const { return renderer_; }  // GL_RENDERER
  const std::string& version() const { return version_; }    // GL_VERSION

  // Uploads (once per Model, cached by address) the geometry and textures the scene needs and sizes
  // the FBO. Call before timing; render() also calls it, so it is optional.
  void prepare(const Scene& scene, int width, int height);
  // One frame: clear + draw every instance + glFinish. shading: Phong (SCENES.md's diffuse) or
  // Unlit (base colour / texel as is); other modes are drawn as Phong.
  void render(const Scene& scene, ShadingMode shading, int width, int height);
  // The last frame as packed RGBA (pack_rgba), row 0 at the top, width * height pixels.
  std::vector<uint32_t> read_pixels() const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Draw {           // one run of consecutive triangles with the same material
    std::size_t first;    // index into the index buffer
    std::size_t count;    // indices
    uint16_t material;
  };
  struct GpuModel {
    unsigned vao = 0, vbo = 0, ibo = 0;
    std::vector<Draw> draws;
  };
  GlPeer() = default;
  bool init(std::string* reason);
  const GpuModel& upload(const struct Model& m);
  unsigned texture_for(const struct Texture* t);
  void resize(int width, int height);

  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string renderer_, version_;
  unsigned program_ = 0, fbo_ = 0, color_rb_ = 0, depth_rb_ = 0;
  int loc_mvp_ = -1, loc_normal_ = -1, loc_light_ = -1, loc_base_ = -1, loc_textured_ = -1, loc_lit_ = -1,
      loc_tex_ = -1, loc_light_scale_ = -1, loc_ambient_ = -1;
  int width_ = 0, height_ = 0;
  std::map<const void*, GpuModel> models_;
  std::map<const void*, unsigned> textures_;
};

// Image agreement: PSNR over the R, G, B channels (inf for identical images) and the share of pixels
// where some channel differs by more than `threshold` levels.
struct ImageDiff {
  double psnr_db = 0.0;
  double share_over = 0.0;  // 0..1
  int max_diff = 0;
  std::size_t pixels_over = 0;
};
ImageDiff compare_images(const uint32_t* a, int a_stride, const uint32_t* b, int b_stride, int width, int height,
                         int threshold = 8);

}  // namespace tr::peer
