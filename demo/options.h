#pragma once
// Options shared by `render`, `demo` and `info` (and in part `check`): shading, projection, backend,
// threads, tiles.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "pipeline/frame_stats.h"
#include "renderer.h"
#include "scene/camera.h"

namespace tr::cli {

struct CommonOptions {
  std::string shading, projection = "perspective", backend = "auto", primitives = "triangles", cull = "back";
  int threads = 0, tile_size = 0;
  bool bilinear = false, verbose = false;

  void add_to(CLI::App& cmd);           // every option below
  void add_settings_to(CLI::App& cmd);  // --primitives, --cull and --bilinear only
  RenderSettings settings(ShadingMode scene_default) const;
  RendererConfig renderer_config() const;  // throws std::invalid_argument for a backend the CPU lacks
  Projection projection_kind() const;
};

// For options whose empty value would otherwise pass for the option not given (`--out ''` had
// written the default file name, `--size ''` the default size).
extern const CLI::Validator kNotEmpty;

// For integer options (in place of CLI::Range, whose message for "abc" or "1.5" was "Value abc not in
// range 0 to 256"): "'abc' is not a whole number (0 to 256)", "300 is outside 0 to 256".
CLI::Validator whole_number_in(long long lo, long long hi);
extern const CLI::Validator kTileSide;  // 0, 16, 32, 64 or 128, written as such ("016" is refused)

// unlit, flat, gouraud or phong; `otherwise` for any other name (an option left empty).
ShadingMode shading_mode(const std::string& name, ShadingMode otherwise);

// (To `to`: stderr where stdout carries a PNG.)
void print_stats(const FrameStats& s, std::FILE* to = stdout);
void print_stages(const char* title, const StageTimes& t, std::FILE* to = stdout);  // one line: each stage's milliseconds

}  // namespace tr::cli
