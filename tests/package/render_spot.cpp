// Renders frame 30 of the spot-console scene with the scalar reference and writes it as a PNG:
// the same picture as `tilerast render --scene spot-console --frame 30 --backend scalar`.
#include <cstdio>
#include <exception>

#include <tilerast/present/png_writer.h>
#include <tilerast/renderer.h>
#include <tilerast/scene/canonical_scenes.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: render_spot OUT.png\n");
    return 2;
  }
  try {
    const tr::SceneSpec& spec = *tr::find_scene("spot-console");
    tr::SceneBuilder builder;
    const tr::Scene scene = builder.build(spec, 30);
    tr::RenderSettings settings;
    settings.shading = spec.shading;
    tr::Renderer renderer(tr::RendererConfig{tr::Backend::Scalar, 1, 0});
    tr::Framebuffer fb(spec.width, spec.height);
    renderer.render(scene, settings, fb);
    tr::write_png(argv[1], fb.view());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_spot: %s\n", e.what());
    return 1;
  }
  return 0;
}
