// tilerast_peer: the canonical scenes rendered by tilerast and by Mesa's llvmpipe (OpenGL 3.3 core
// on the CPU, EGL surfaceless), timed side by side, with the two images compared and optionally
// written out.
//
//   tilerast_peer [--scene NAME] [--threads N] [--gl-threads N] [--frames N] [--rounds N]
//                 [--out-dir DIR] [--size WxH]
//
// --threads: tilerast's threads (default: every core); --gl-threads: LP_NUM_THREADS for llvmpipe
// (default: the same). llvmpipe reads it once per process, so finding its best setting takes one
// run per value (bench/run_bench.sh --peer does 1 and 2). Exits 3 when llvmpipe cannot be had
// (no EGL display, or another renderer), 2 on a usage error.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "backend.h"
#include "gl_peer.h"
#include "present/png_writer.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

[[noreturn]] void usage(const char* msg) {
  std::fprintf(stderr,
               "tilerast_peer: %s\n"
               "usage: tilerast_peer [--scene NAME] [--threads N] [--gl-threads N] [--frames N] [--rounds N] [--out-dir DIR] "
               "[--size WxH]\n"
               "  scenes: %s\n",
               msg, tr::canonical_scene_list().c_str());
  std::exit(2);
}

int parse_int(const char* s, const char* what, int lo, int hi) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) usage((std::string("bad ") + what + ": " + s).c_str());
  return static_cast<int>(v);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_name, out_dir;
  int threads = 0, gl_threads = 0, frames = 30, rounds = 3, size_w = 0, size_h = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(("missing value for " + a).c_str());
      return argv[++i];
    };
    if (a == "--scene") {
      scene_name = value();
      if (tr::find_scene(scene_name) == nullptr) usage(("unknown scene: " + scene_name).c_str());
    } else if (a == "--threads") {
      threads = parse_int(value(), "--threads", 1, 1024);
    } else if (a == "--gl-threads") {
      gl_threads = parse_int(value(), "--gl-threads", 1, 1024);
    } else if (a == "--frames") {
      frames = parse_int(value(), "--frames", 1, 100000);
    } else if (a == "--rounds") {
      rounds = parse_int(value(), "--rounds", 1, 1000);
    } else if (a == "--out-dir") {
      out_dir = value();
    } else if (a == "--size") {
      const std::string s = value();
      const std::size_t x = s.find('x');
      if (x == std::string::npos) usage("--size wants WxH");
      size_w = parse_int(s.substr(0, x).c_str(), "--size width", 1, tr::kMaxFrameSide);
      size_h = parse_int(s.substr(x + 1).c_str(), "--size height", 1, tr::kMaxFrameSide);
    } else if (a == "-h" || a == "--help") {
      usage("help");
    } else {
      usage(("unknown argument: " + a).c_str());
    }
  }
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (gl_threads == 0) gl_threads = threads;

  // llvmpipe reads LP_NUM_THREADS when its screen is created: before any EGL call.
  tr::peer::configure_llvmpipe_env(gl_threads);
  std::string reason;
  std::unique_ptr<tr::peer::GlPeer> gl = tr::peer::GlPeer::create(&reason);
  if (!gl) {
    // Exit 3, not 0: a script must be able to tell a comparison that did not happen (usage errors
    // are 2).
    std::fprintf(stderr, "tilerast_peer: llvmpipe peer unavailable: %s\n", reason.c_str());
    return 3;
  }
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);

  const tr::Backend backend = tr::best_backend();
  tr::Renderer renderer({backend, threads, 0});
  tr::SceneBuilder builder;

  std::printf("GL_RENDERER: %s\nGL_VERSION: %s\n", gl->renderer().c_str(), gl->version().c_str());
  std::printf("tilerast backend %s, %d threads; LP_NUM_THREADS=%d; %d frames per scene (frame k rotates k deg), "
              "%d rounds of each renderer drawing all of them in a row, alternating; medians of per-frame wall time "
              "(tilerast: render(); llvmpipe: clear + draw + glFinish)\n\n",
              tr::backend_name(backend), threads, gl_threads, frames, rounds);
  std::printf("| scene | size | tilerast ms (median) | llvmpipe ms (median) | ratio (llvmpipe / tilerast) "
              "| PSNR dB (frame 0) | pixels > 8 levels |\n");
  std::printf("| --- | --- | ---: | ---: | ---: | ---: | ---: |\n");
  std::fflush(stdout);

  for (const tr::SceneSpec& base_spec : tr::canonical_scenes()) {
    if (!scene_name.empty() && base_spec.name != scene_name) continue;
    tr::SceneSpec spec = base_spec;
    if (size_w > 0) spec.width = size_w, spec.height = size_h;

    std::vector<tr::Scene> scenes;
    scenes.reserve(frames);
    for (int k = 0; k < frames; ++k) scenes.push_back(builder.build(spec, k));
    tr::RenderSettings settings;
    settings.shading = spec.shading;
    tr::Framebuffer fb(spec.width, spec.height);

    // Frame 0, untimed: warms both up (llvmpipe compiles its shader variants on first draw) and is
    // the pair of images compared and written.
    renderer.render(scenes[0], settings, fb);
    gl->render(scenes[0], spec.shading, spec.width, spec.height);
    const std::vector<uint32_t> gl_pixels = gl->read_pixels();
    const tr::ImageView tv = fb.view();
    const tr::peer::ImageDiff d =
        tr::peer::compare_images(tv.pixels, tv.stride, gl_pixels.data(), spec.width, spec.width, spec.height, 8);
    if (!out_dir.empty()) {
      tr::write_png(out_dir + "/" + spec.name + "-tilerast.png", tv);
      tr::write_png(out_dir + "/" + spec.name + "-llvmpipe.png",
                    tr::ImageView{gl_pixels.data(), spec.width, spec.height, spec.width});
    }

    // Each renderer draws the whole sequence in a row, as an animation or a benchmark loop does,
    // so each is timed in its steady state (its caches and worker threads warm); the renderers
    // alternate for several rounds so that load from other processes on a shared machine falls on
    // both alike. (Interleaving single frames instead charged each frame with the other renderer
    // having evicted its caches and let its workers fall asleep: tilerast's 0.23 ms console frame
    // measured 0.33 ms that way.)
    std::vector<double> t_ms, g_ms;
    for (int r = 0; r < rounds; ++r) {
      for (int k = 0; k < frames; ++k) {
        const auto t0 = Clock::now();
        renderer.render(scenes[k], settings, fb);
        t_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      for (int k = 0; k < frames; ++k) {
        const auto t0 = Clock::now();
        gl->render(scenes[k], spec.shading, spec.width, spec.height);
        g_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
    }
    const double tm = median(t_ms), gm = median(g_ms);
    char psnr[32];
    if (std::isinf(d.psnr_db)) {
      std::snprintf(psnr, sizeof psnr, "inf");
    } else {
      std::snprintf(psnr, sizeof psnr, "%.2f", d.psnr_db);
    }
    std::printf("| %s | %dx%d | %.3f | %.3f | %.2f | %s | %.4f%% (%zu, max %d) |\n", spec.name.c_str(), spec.width,
                spec.height, tm, gm, tm > 0 ? gm / tm : 0.0, psnr, 100.0 * d.share_over, d.pixels_over,
                d.max_diff);
    std::fflush(stdout);
  }
  for (const std::string& w : builder.warnings()) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return 0;
}
