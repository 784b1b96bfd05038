// `tilerast render`: one canonical scene (or any OBJ) to PNG, or N frames timed.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "commands.h"
#include "options.h"
#include "present/png_writer.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace tr::cli {
namespace {

struct RenderOptions {
  std::string scene, model, size, out, view = "color";
  int frame = 0, frames = 0;
  double distance = kCanonicalDistance;
  CommonOptions common;
};

// Depth as grey: the closest drawn pixel white, the farthest drawn one dark, nothing drawn black.
std::vector<uint32_t> depth_image(const Framebuffer& fb) {
  float lo = std::numeric_limits<float>::infinity(), hi = 0.0f;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) {
      const float d = fb.depth(x, y);
      if (d > 0.0f) lo = std::min(lo, d), hi = std::max(hi, d);
    }
  std::vector<uint32_t> img(static_cast<std::size_t>(fb.width()) * fb.height());
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) {
      const float d = fb.depth(x, y);
      uint32_t g = 0;
      if (d > 0.0f) g = static_cast<uint32_t>(std::lround(40.0f + 215.0f * (hi > lo ? (d - lo) / (hi - lo) : 1.0f)));
      img[static_cast<std::size_t>(y) * fb.width() + x] = pack_rgba(g, g, g);
    }
  return img;
}

// Overdraw as a heat map and a summary. Up to 5 fragments a pixel: 0 black, 1 blue, 2 green,
// 3 yellow, 4 orange, 5 red. A frame with more (quads-64 has 64) spreads 1 .. its maximum over the
// same colours on a log scale, so that its layers show (at 5+ red, quads-64 was one red square).
uint32_t heat_colour(uint32_t n, uint32_t max_count) {
  static const glm::vec3 stops[] = {{30, 60, 200}, {40, 180, 60}, {230, 220, 40}, {240, 140, 30}, {220, 30, 30}};
  if (n == 0) return pack_rgba(0, 0, 0);
  const float t = max_count <= 5 ? float(n - 1) : 4.0f * std::log(float(n)) / std::log(float(max_count));
  const int i = std::min(3, int(t));
  const glm::vec3 c = glm::mix(stops[i], stops[i + 1], std::min(1.0f, t - float(i)));
  return pack_rgba(uint32_t(std::lround(c.x)), uint32_t(std::lround(c.y)), uint32_t(std::lround(c.z)));
}

std::vector<uint32_t> overdraw_image(const Framebuffer& fb, std::string& summary) {
  std::map<uint32_t, uint64_t> histogram;
  uint64_t sum = 0, covered = 0;
  uint32_t max_count = 0;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) max_count = std::max(max_count, fb.overdraw(x, y));
  std::vector<uint32_t> img(static_cast<std::size_t>(fb.width()) * fb.height());
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) {
      const uint32_t n = fb.overdraw(x, y);
      ++histogram[std::min<uint32_t>(n, 5)];
      sum += n;
      covered += n > 0;
      img[static_cast<std::size_t>(y) * fb.width() + x] = heat_colour(n, max_count);
    }
  char line[256];
  std::snprintf(line, sizeof line, "overdraw: %llu fragments on %llu covered pixels (%.2f per covered pixel), max %u;",
                static_cast<unsigned long long>(sum), static_cast<unsigned long long>(covered),
                covered ? double(sum) / double(covered) : 0.0, max_count);
  summary = line;
  for (const auto& [n, count] : histogram) {
    std::snprintf(line, sizeof line, " %s%u: %llu", n == 5 ? ">=" : "", n, static_cast<unsigned long long>(count));
    summary += line;
  }
  if (max_count > 5) {
    std::snprintf(line, sizeof line, "; colours on a log scale, 1 blue to %u red", max_count);
    summary += line;
  }
  return img;
}

int run_render(RenderOptions& o) {
  if (o.scene.empty() == o.model.empty()) throw CLI::ValidationError("render", "give exactly one of --scene or --model");
  // What is printed goes to stderr when the PNG goes to stdout ("-", or a path that is stdout's file).
  const bool png_on_stdout = !o.out.empty() && writes_to_stdout(o.out);
  std::FILE* const messages = png_on_stdout ? stderr : stdout;
  if (png_on_stdout && ::isatty(STDOUT_FILENO)) {
    throw CLI::ValidationError("--out", o.out + " would write the PNG to the terminal; redirect standard output");
  }
  SceneBuilder builder;
  const SceneSpec* spec = nullptr;
  int width = 1920, height = 1080;
  if (!o.scene.empty()) {
    spec = find_scene(o.scene);
    if (!spec) throw CLI::ValidationError("--scene", "unknown scene '" + o.scene + "' (known: " + canonical_scene_list() + ")");
    width = spec->width;
    height = spec->height;
  }
  if (!o.size.empty()) parse_size(o.size, width, height);
  if (spec && spec->fixed_view() && o.distance != kCanonicalDistance) {
    std::fprintf(stderr, "tilerast: warning: quads-64's camera is fixed (at the origin); --distance ignored\n");
  }
  RenderSettings settings = o.common.settings(spec ? spec->shading : ShadingMode::Phong);
  // Lines and points are drawn over the colour alone (no depth, no fragment counts).
  if (o.view != "color" && settings.primitives != PrimitiveMode::Triangles) {
    std::fprintf(stderr, "tilerast: warning: --view %s shows what triangles wrote; %s write no depth and count no fragments\n",
                 o.view.c_str(), settings.primitives == PrimitiveMode::Wireframe ? "wireframe lines" : "points");
  }
  Renderer renderer(o.common.renderer_config());
  Framebuffer fb(width, height);
  fb.enable_overdraw(o.view == "overdraw");
  const Projection projection = o.common.projection_kind();

  auto build = [&](int k) {
    if (spec) {
      SceneSpec sized = *spec;
      sized.width = width;
      sized.height = height;
      return builder.build(sized, k, projection, static_cast<float>(o.distance));
    }
    return builder.build_model(o.model, k, width, height, projection, static_cast<float>(o.distance));
  };
  FrameStats stats;
  if (o.frames > 0) {
    std::vector<double> ms;
    std::vector<StageTimes> stages;
    for (int k = 0; k < o.frames; ++k) {
      const Scene scene = build(k);
      const auto t0 = std::chrono::steady_clock::now();
      renderer.render(scene, settings, fb, &stats);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      stages.push_back(stats.stages);
    }
    auto median_of = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    };
    // The first frame sizes the buffers and touches their pages (sphere-1m: 486 ms against a 26 ms
    // median), so it is given on its own and the others' figures are without it.
    const double first = ms.front();
    if (ms.size() > 1) {
      ms.erase(ms.begin());
      stages.erase(stages.begin());
    }
    char after_first[64] = "";
    if (o.frames > 1) std::snprintf(after_first, sizeof after_first, "; the first frame (not counted) %.3f ms", first);
    const auto [fastest, slowest] = std::minmax_element(ms.begin(), ms.end());
    std::fprintf(messages, "%s %dx%d %s, %s, tile %d: %s, median %.3f ms, min %.3f ms, max %.3f ms%s\n",
                spec ? spec->name.c_str() : o.model.c_str(), width, height, backend_name(renderer.backend()),
                count_of(renderer.threads(), "thread").c_str(), renderer.tile_size_for(width, height),
                count_of(o.frames, "frame").c_str(), median_of(ms), *fastest, *slowest, after_first);
    // With -v, also each stage's median over the frames (so they need not add up to the frame's median).
    if (o.common.verbose) {
      auto stage_median = [&](double StageTimes::*field) {
        std::vector<double> v;
        for (const StageTimes& t : stages) v.push_back(t.*field);
        return median_of(v);
      };
      print_stages("stages (median ms):",
                   {stage_median(&StageTimes::prepare), stage_median(&StageTimes::band_start), stage_median(&StageTimes::vertex),
                    stage_median(&StageTimes::primitive), stage_median(&StageTimes::raster), stage_median(&StageTimes::lines)},
                   messages);
    }
  } else {
    const Scene scene = build(o.frame);
    renderer.render(scene, settings, fb, &stats);
  }
  // Models load on the first build(); their warnings (missing textures...) are printed once.
  for (const std::string& w : builder.warnings()) std::fprintf(stderr, "tilerast: warning: %s\n", w.c_str());
  if (o.common.verbose) print_stats(stats, messages, o.frames > 1);

  if (o.frames > 0 && o.out.empty()) return 0;
  if (o.out.empty()) {
    // (Named after the model's file: teapot.obj gives teapot-frame0.png, and a second model's
    // render no longer replaces the first's, as model-frame0.png had.)
    const std::string stem = std::filesystem::path(o.model).stem().string();
    o.out = (spec ? spec->name : stem.empty() ? std::string("model") : stem) + "-frame" + std::to_string(o.frame) +
            (o.view == "color" ? "" : "-" + o.view) + ".png";
  }
  // The PNG would replace the model it was rendered from, or one of its textures (the same file,
  // by any name: --out texture.png had replaced the model's texture.png).
  if (!spec) {
    struct stat out_st;
    const auto same_file = [&](const std::string& path) {
      struct stat st;
      return ::stat(path.c_str(), &st) == 0 && st.st_dev == out_st.st_dev && st.st_ino == out_st.st_ino;
    };
    const Model& model = builder.model_file(o.model);
    if (::stat(o.out.c_str(), &out_st) == 0) {
      if (same_file(model.source)) throw std::invalid_argument("--out " + o.out + " is the model " + model.source + "; not overwritten");
      for (const Material& m : model.materials) {
        if (m.texture && same_file(m.texture->source)) {
          throw std::invalid_argument("--out " + o.out + " is the texture " + m.texture->source + " of the model; not overwritten");
        }
      }
    }
  }
  std::string summary;
  if (o.view == "color") {
    write_png(o.out, fb.view());
  } else {
    const std::vector<uint32_t> img = o.view == "depth" ? depth_image(fb) : overdraw_image(fb, summary);
    write_png(o.out, ImageView{img.data(), width, height, width});
  }
  if (!summary.empty()) std::fprintf(messages, "%s\n", summary.c_str());
  std::fprintf(messages, "wrote %s (%dx%d, %s, %s, %s, tile %d)\n", o.out == "-" ? "standard output" : o.out.c_str(), width,
               height, o.view.c_str(), backend_name(renderer.backend()), count_of(renderer.threads(), "thread").c_str(),
               renderer.tile_size_for(width, height));
  return 0;
}

}  // namespace

Command add_render_command(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand("render", "Render a canonical scene (SCENES.md) or an OBJ model to PNG");
  cmd->add_option("--scene", o->scene, "Canonical scene: " + canonical_scene_list());
  cmd->add_option("--model", o->model, "An OBJ file, placed, lit and seen as the canonical scenes are");
  CLI::Option* frame = cmd->add_option("--frame", o->frame, "Frame k: the model turned k degrees about +Y")->transform(whole_number_in(0, 1000000));
  cmd->add_option("--frames", o->frames, "Render frames 0..N-1 and print median/min/max ms per frame (with -v, each stage's median too); the PNG is of frame N-1")
      ->transform(whole_number_in(1, 1000000))
      ->excludes(frame);
  cmd->add_option("--size", o->size, "Frame size WxH (default: the scene's)")->check(kNotEmpty);
  cmd->add_option("--distance", o->distance,
                  "The camera's distance from the model's centre (default 2.5, SCENES.md's; below 1 the camera is inside the "
                  "placed model's bounding sphere and the near plane cuts it; quads-64's camera does not move)")
      ->transform(decimal_in(0.01, 1000));
  cmd->add_option("--view", o->view, "What to write: color, depth or overdraw")->check(CLI::IsMember({"color", "depth", "overdraw"}));
  cmd->add_option("--out", o->out,
                  "PNG file to write (- for standard output; default: SCENE-frameK.png, or MODEL-frameK.png after the OBJ's name, with -depth "
                  "or -overdraw for those views, in the working directory; with --frames, none unless given)")
      ->check(kNotEmpty);
  o->common.add_to(*cmd);
  return [o] { return run_render(*o); };
}

}  // namespace tr::cli
