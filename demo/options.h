#pragma once
// Options shared by the commands: `render` and `demo` take them all (add_to), `info` the engine's
// (add_engine_to: backend, threads, tiles), `check` the settings (add_settings_to: primitives,
// cull, filter) beside lists of its own.
#include <cstdio>
#include <exception>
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
  void add_engine_to(CLI::App& cmd);    // --backend, --threads and --tile-size only
  RenderSettings settings(ShadingMode scene_default) const;
  RendererConfig renderer_config() const;  // throws CLI::ValidationError for a backend the CPU lacks
  Projection projection_kind() const;
};

// For options whose empty value would otherwise pass for the option not given (`--out ''` had
// written the default file name, `--size ''` the default size).
extern const CLI::Validator kNotEmpty;

// For integer options (in place of CLI::Range, whose message for "abc" or "1.5" was "Value abc not in
// range 0 to 256"): "'abc' is not a whole number (0 to 256)", "300 is outside 0 to 256". Decimal only
// ("010" is 10, "0x10" is refused). A transform: give it with ->transform, not ->check.
CLI::Validator whole_number_in(long long lo, long long hi);
// The same for a decimal number ("0.5", "2"; no exponent, "inf" or "nan").
CLI::Validator decimal_in(double lo, double hi);
extern const CLI::Validator kTileSide;  // 0, 16, 32, 64 or 128, decimal ("016" is 16); a transform

// A comma-separated list option (check's --scene a,b), as ->transform(list_of_items(item)) on a
// std::vector<std::string> option without a delimiter: each argument's items trimmed of spaces,
// empty ones dropped, each checked (and normalized) by `item`; a list with no item is refused.
// (CLI11's own delimiter turned `--scene ,` into no values, and the option then took the next
// argument, `--backend`, as a scene.) list_items then gives the items of every argument in order,
// each once; list_numbers the same as numbers (for items list_of_items has checked).
CLI::Validator list_of_items(const CLI::Validator& item);
// "1 frame", "2 frames".
std::string count_of(long long n, const std::string& noun);
std::vector<std::string> list_items(const std::vector<std::string>& lists);
std::vector<int> list_numbers(const std::vector<std::string>& lists);

// unlit, flat, gouraud or phong; `otherwise` for any other name (an option left empty).
ShadingMode shading_mode(const std::string& name, ShadingMode otherwise);

// What an error line says of an exception: its what(), but "out of memory" for std::bad_alloc
// (whose what() is "std::bad_alloc").
std::string error_text(const std::exception& e);

// (To `to`: stderr where stdout carries a PNG.)
// last_of_several: the statistics are the last of a run's frames (render --frames N), said in the
// stages' title.
void print_stats(const FrameStats& s, std::FILE* to = stdout, bool last_of_several = false);
void print_stages(const char* title, const StageTimes& t, std::FILE* to = stdout);  // one line: each stage's milliseconds

}  // namespace tr::cli
