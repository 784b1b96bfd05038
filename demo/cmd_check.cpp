// `tilerast check`: renders scenes with every SIMD backend, thread count and tile size asked for and
// compares each frame's colour and depth, byte for byte, with the scalar reference's (one thread,
// 64-pixel tiles). The tests do this on reduced scenes; this is the same check on this machine, at
// full size, on any model. Exit status as cmp's: 0 all identical, 1 some frame differs, 2 trouble.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "options.h"
#include "pipeline/frame_compare.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace tr::cli {
namespace {

// The lists as given (list_of_items), and as items once parsed (items()).
struct CheckOptions {
  std::vector<std::string> scenes, models, backends, shadings, projections = {"perspective"};
  std::vector<std::string> frame_lists = {"0,17,123"}, thread_lists = {"1,2,3,8"}, tile_lists = {"16,32,64,128"};
  std::vector<std::string> distance_lists = {"2.5"};
  std::vector<int> frames, threads, tiles;
  std::vector<float> distances;
  std::string size;
  CommonOptions common;  // primitives, cull, bilinear and -v (its backend, threads and tile size are not used)
};

struct Config {
  Backend backend;
  int threads, tile;
};

// One image to check: a scene or model, its frame and settings.
struct Case {
  const SceneSpec* spec;  // nullptr for a model
  std::string model;
  int frame;
  ShadingMode shading;
  Projection projection;
  float distance;
};

std::vector<ShadingMode> shadings_of(const std::vector<std::string>& names, ShadingMode scene_default) {
  if (names.empty()) return {scene_default};
  std::vector<ShadingMode> out;
  for (const std::string& n : names) {
    if (n == "all") return {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong};
    out.push_back(shading_mode(n, scene_default));
  }
  return out;
}

std::vector<Projection> projections_of(const std::vector<std::string>& names) {
  std::vector<Projection> out;
  for (const std::string& n : names) {
    if (n == "all") return {Projection::Perspective, Projection::Orthographic};
    out.push_back(n == "ortho" ? Projection::Orthographic : Projection::Perspective);
  }
  return out;
}

std::vector<Backend> backends_of(const std::vector<std::string>& names) {
  std::vector<Backend> out;
  if (names.empty()) {
    for (Backend b : supported_backends())
      if (b != Backend::Scalar) out.push_back(b);
    if (out.empty()) throw std::invalid_argument("this CPU has no SIMD backend to check (it has: " + cpu_isa_summary() + ")");
    return out;
  }
  for (const std::string& n : names) {
    const Backend b = *parse_backend(n);  // the option's check allows only backend names
    if (!backend_supported(b)) throw std::invalid_argument("backend " + n + " is not supported by this CPU (it has: " + cpu_isa_summary() + ")");
    out.push_back(b);
  }
  return out;
}

std::string list_of(const std::vector<int>& v) {
  std::string s;
  for (int x : v) s += (s.empty() ? "" : " ") + std::to_string(x);
  return s;
}

int run_check(CheckOptions o) {
  o.scenes = list_items(o.scenes);
  o.backends = list_items(o.backends);
  o.shadings = list_items(o.shadings);
  o.projections = list_items(o.projections);
  o.frames = list_numbers(o.frame_lists);
  o.threads = list_numbers(o.thread_lists);
  o.tiles = list_numbers(o.tile_lists);
  for (const std::string& d : list_items(o.distance_lists)) o.distances.push_back(std::stof(d));
  const auto start = std::chrono::steady_clock::now();
  const std::vector<Backend> backends = backends_of(o.backends);
  std::vector<const SceneSpec*> specs;
  for (const std::string& name : o.scenes) {
    const SceneSpec* spec = find_scene(name);
    if (!spec) throw std::invalid_argument("unknown scene '" + name + "' (known: " + canonical_scene_list() + ")");
    specs.push_back(spec);
  }
  if (o.scenes.empty() && o.models.empty())
    for (const SceneSpec& s : canonical_scenes()) specs.push_back(&s);
  int fixed_w = 0, fixed_h = 0;
  if (!o.size.empty()) parse_size(o.size, fixed_w, fixed_h);

  // Models load (and fail) before anything is printed: a bad one is a one-line error.
  SceneBuilder builder;
  for (const std::string& model : o.models) builder.build_model(model, 0, 16, 16, Projection::Perspective);

  std::vector<Config> configs;
  for (Backend b : backends)
    for (int t : o.threads)
      for (int tile : o.tiles) configs.push_back({b, t, tile});
  std::string backend_list;
  for (Backend b : backends) backend_list += std::string(backend_list.empty() ? "" : " ") + backend_name(b);
  std::printf("against the scalar reference (1 thread, 64-pixel tiles): backends %s x threads %s x tiles %s (%s a frame)\n",
              backend_list.c_str(), list_of(o.threads).c_str(), list_of(o.tiles).c_str(),
              count_of(static_cast<long long>(configs.size()), "configuration").c_str());

  // One renderer per thread count: switching its backend and tile size is free, its threads are not.
  Renderer reference(RendererConfig{Backend::Scalar, 1, 64});
  std::map<int, std::unique_ptr<Renderer>> renderers;
  for (int t : o.threads)
    if (!renderers[t]) renderers[t] = std::make_unique<Renderer>(RendererConfig{backends.front(), t, 0});

  std::vector<Case> cases;
  for (const SceneSpec* spec : specs)
    for (ShadingMode m : shadings_of(o.shadings, spec->shading))
      for (Projection p : projections_of(o.projections))
        for (float dist : spec->fixed_view() ? std::vector<float>{kCanonicalDistance} : o.distances)
          for (int k : o.frames) cases.push_back({spec, {}, k, m, p, dist});
  for (const std::string& model : o.models)
    for (ShadingMode m : shadings_of(o.shadings, ShadingMode::Phong))
      for (Projection p : projections_of(o.projections))
        for (float dist : o.distances)
          for (int k : o.frames) cases.push_back({nullptr, model, k, m, p, dist});

  // For the tests of this command: TILERAST_TEST_CHECK_CORRUPT=1 changes one pixel of the first
  // configuration's frame, so that the reporting of a difference can be seen end to end.
  const char* corrupt_env = std::getenv("TILERAST_TEST_CHECK_CORRUPT");
  const bool corrupt = corrupt_env && std::string(corrupt_env) == "1";

  std::size_t renders = 0, differing = 0, frames_differing = 0;
  for (const Case& c : cases) {
    int w = c.spec ? c.spec->width : 1920, h = c.spec ? c.spec->height : 1080;
    if (fixed_w > 0) w = fixed_w, h = fixed_h;
    Scene scene;
    if (c.spec) {
      SceneSpec sized = *c.spec;
      sized.width = w;
      sized.height = h;
      scene = builder.build(sized, c.frame, c.projection, c.distance);
    } else {
      scene = builder.build_model(c.model, c.frame, w, h, c.projection, c.distance);
    }
    RenderSettings settings = o.common.settings(c.shading);
    Framebuffer ref(w, h), got(w, h);
    reference.render(scene, settings, ref);
    char what[512];
    char distance[32] = "";
    if (c.distance != kCanonicalDistance) std::snprintf(distance, sizeof distance, " distance %g", c.distance);
    std::snprintf(what, sizeof what, "%s %dx%d frame %d %s %s%s", c.spec ? c.spec->name.c_str() : c.model.c_str(), w, h,
                  c.frame, shading_name(c.shading), c.projection == Projection::Orthographic ? "ortho" : "perspective",
                  distance);
    std::vector<std::string> failures;
    for (std::size_t i = 0; i < configs.size(); ++i) {
      const Config& cfg = configs[i];
      Renderer& r = *renderers[cfg.threads];
      r.set_backend(cfg.backend);
      r.set_tile_size(cfg.tile);
      got.clear(0xdeadbeefu, -1.0f);  // nothing of the previous frame may survive
      const auto t0 = std::chrono::steady_clock::now();
      r.render(scene, settings, got);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (corrupt && i == 0) got.color_row(h / 2)[w / 2] ^= 0x00010000u;
      const FrameDifference d = compare_frames(ref, got);
      ++renders;
      char line[160];
      std::snprintf(line, sizeof line, "%s, %d thread%s, tile %d%s", backend_name(cfg.backend), cfg.threads,
                    cfg.threads == 1 ? "" : "s", r.tile_size_for(w, h), cfg.tile == 0 ? " (automatic)" : "");
      if (!d.identical()) failures.push_back(std::string(line) + ": " + d.describe());
      if (o.common.verbose) std::printf("  %s %s: %s (%.2f ms)\n", what, line, d.identical() ? "identical" : "DIFFERS", ms);
    }
    if (failures.empty()) {
      std::printf("%s: identical in all %zu\n", what, configs.size());
    } else {
      std::printf("%s: %zu of %zu differ\n", what, failures.size(), configs.size());
      for (const std::string& f : failures) std::printf("  %s\n", f.c_str());
      differing += failures.size();
      ++frames_differing;
    }
    std::fflush(stdout);
  }
  for (const std::string& w : builder.warnings()) std::fprintf(stderr, "tilerast: warning: %s\n", w.c_str());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (differing == 0) {
    std::printf("identical: %s x %s, %s (%.1f s)\n", count_of(static_cast<long long>(cases.size()), "frame").c_str(),
                count_of(static_cast<long long>(configs.size()), "configuration").c_str(),
                count_of(static_cast<long long>(renders), "render").c_str(), seconds);
    return 0;
  }
  std::printf("DIFFERENT: %zu of %zu renders (%zu of %zu frames) differ from the scalar reference (%.1f s)\n",
              differing, renders, frames_differing, cases.size(), seconds);
  return 1;
}

}  // namespace

Command add_check_command(CLI::App& app) {
  auto o = std::make_shared<CheckOptions>();
  CLI::App* cmd = app.add_subcommand(
      "check",
      "Compare every SIMD backend x threads x tile size with the scalar reference, byte for byte (colour and depth); "
      "exit 0 when all are identical, 1 when any differs, 2 on an error");
  // (Scene names are checked by run_check, which lists the known ones.)
  const CLI::Validator any_name([](std::string&) { return std::string(); }, "NAME");
  cmd->add_option("--scene", o->scenes, "Canonical scenes (default: all of them unless --model is given): " + canonical_scene_list())
      ->transform(list_of_items(any_name));
  cmd->add_option("--model", o->models, "OBJ files, placed, lit and seen as the canonical scenes are (1920x1080 unless --size)");
  cmd->add_option("--frame", o->frame_lists, "Frames k: the model turned k degrees about +Y (default: 0,17,123)")
      ->transform(list_of_items(whole_number_in(0, 1000000)));
  cmd->add_option("--size", o->size, "Frame size WxH (default: each scene's)")->check(kNotEmpty);
  cmd->add_option("--backend", o->backends, "Backends to compare (default: every SIMD backend this CPU has)")
      ->transform(list_of_items(CLI::IsMember({"scalar", "sse41", "avx2", "avx512"})));
  cmd->add_option("--threads", o->thread_lists, "Thread counts (default: 1,2,3,8)")
      ->transform(list_of_items(whole_number_in(1, kMaxThreads)));
  cmd->add_option("--tile-size", o->tile_lists, "Tile sides (default: 16,32,64,128; 0 = automatic)")
      ->transform(list_of_items(kTileSide));
  cmd->add_option("--shading", o->shadings, "unlit, flat, gouraud, phong or all (default: the scene's)")
      ->transform(list_of_items(CLI::IsMember({"unlit", "flat", "gouraud", "phong", "all"})));
  cmd->add_option("--projection", o->projections, "perspective, ortho or all (default: perspective)")
      ->transform(list_of_items(CLI::IsMember({"perspective", "ortho", "all"})));
  cmd->add_option("--distance", o->distance_lists,
                  "Camera distances from the model's centre (default: 2.5, SCENES.md's; below 1 the near plane cuts the "
                  "model; quads-64's camera does not move)")
      ->transform(list_of_items(decimal_in(0.01, 1000)));
  o->common.add_settings_to(*cmd);
  cmd->add_flag("-v,--verbose", o->common.verbose, "One line per configuration, with its time");
  return [o] {
    try {
      return run_check(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "tilerast: error: %s\n", error_text(e).c_str());
      return 2;
    }
  };
}

}  // namespace tr::cli
