#include "options.h"

#include <algorithm>
#include <new>
#include <charconv>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "pipeline/framebuffer.h"

namespace tr::cli {

void CommonOptions::add_to(CLI::App& cmd) {
  cmd.add_option("--shading", shading, "unlit, flat, gouraud or phong (default: the scene's)")
      ->check(CLI::IsMember({"unlit", "flat", "gouraud", "phong"}));
  cmd.add_option("--projection", projection, "perspective or ortho")->check(CLI::IsMember({"perspective", "ortho"}));
  add_settings_to(cmd);
  add_engine_to(cmd);
  cmd.add_flag("-v,--verbose", verbose, "Print the frame statistics and the time of each stage");
}

void CommonOptions::add_engine_to(CLI::App& cmd) {
  cmd.add_option("--backend", backend, "scalar, sse41, avx2, avx512 or auto (the best this CPU has)")
      ->check(CLI::IsMember({"auto", "scalar", "sse41", "avx2", "avx512"}));
  cmd.add_option("--threads", threads, "Worker threads (0 = every core)")->transform(whole_number_in(0, kMaxThreads));
  cmd.add_option("--tile-size", tile_size, "Tile side in pixels: 16, 32, 64 or 128 (0 = automatic)")
      ->transform(kTileSide);
}

void CommonOptions::add_settings_to(CLI::App& cmd) {
  cmd.add_option("--primitives", primitives,
                 "triangles, wireframe (the edges alone, over the colour, without a depth test) or points (the "
                 "triangles, and each visible vertex as a dot over them)")
      ->check(CLI::IsMember({"triangles", "wireframe", "points"}));
  cmd.add_option("--cull", cull, "back, front or none")->check(CLI::IsMember({"back", "front", "none"}));
  cmd.add_flag("--bilinear", bilinear, "Bilinear texture filtering (nearest by default)");
}

CLI::Validator whole_number_in(long long lo, long long hi) {
  const std::string range = std::to_string(lo) + " to " + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range](std::string& s) {
        long long value = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
        if (s.empty() || end != s.data() + s.size() || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          return "'" + s + "' is not a whole number (" + range + ")";
        }
        if (ec == std::errc::result_out_of_range || value < lo || value > hi) return s + " is outside " + range;
        // Handed on as plain decimal: CLI11's own conversion reads "010" as octal 8.
        s = std::to_string(value);
        return std::string();
      },
      "INT in [" + std::to_string(lo) + " - " + std::to_string(hi) + "]", "whole number in " + range);
}

CLI::Validator decimal_in(double lo, double hi) {
  char range[64];
  std::snprintf(range, sizeof range, "%g to %g", lo, hi);
  const std::string r = range;
  char bracket[64];  // (as CLI11 writes an integer range)
  std::snprintf(bracket, sizeof bracket, "%g - %g", lo, hi);
  return CLI::Validator(
      [lo, hi, r](std::string& s) {
        double value = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value, std::chars_format::fixed);
        // (from_chars alone takes "nan", "inf" and a sign.)
        if (s.empty() || s.find_first_not_of("0123456789.") != std::string::npos || end != s.data() + s.size() ||
            ec != std::errc()) {
          return "'" + s + "' is not a decimal number (" + r + ")";
        }
        if (!(value >= lo && value <= hi)) return s + " is outside " + r;
        return std::string();
      },
      "NUMBER in [" + std::string(bracket) + "]", "decimal number in " + r);
}

namespace {
// The items of one comma-separated argument, trimmed of spaces, empty ones dropped.
std::vector<std::string> comma_items(const std::string& s) {
  std::vector<std::string> items;
  for (std::size_t begin = 0; begin <= s.size();) {
    const std::size_t end = std::min(s.find(',', begin), s.size());
    std::string one = s.substr(begin, end - begin);
    one.erase(0, one.find_first_not_of(' '));
    one.erase(one.find_last_not_of(' ') + 1);
    if (!one.empty()) items.push_back(std::move(one));
    begin = end + 1;
  }
  return items;
}
}  // namespace

CLI::Validator list_of_items(const CLI::Validator& item) {
  return CLI::Validator(
      [item](std::string& s) {
        std::string joined;
        for (std::string one : comma_items(s)) {
          const std::string why = item(one);
          if (!why.empty()) return why;
          joined += (joined.empty() ? "" : ",") + one;
        }
        if (joined.empty()) return "'" + s + "' is an empty list";
        s = joined;
        return std::string();
      },
      item.get_description() + "[,...]", "list of " + item.get_name());
}

std::string error_text(const std::exception& e) {
  return dynamic_cast<const std::bad_alloc*>(&e) ? "out of memory" : e.what();
}

std::string count_of(long long n, const std::string& noun) { return std::to_string(n) + " " + noun + (n == 1 ? "" : "s"); }

std::vector<std::string> list_items(const std::vector<std::string>& lists) {
  std::vector<std::string> items;
  for (const std::string& list : lists)
    for (std::string& one : comma_items(list))
      if (std::find(items.begin(), items.end(), one) == items.end()) items.push_back(std::move(one));
  return items;
}

std::vector<int> list_numbers(const std::vector<std::string>& lists) {
  std::vector<int> out;
  for (const std::string& item : list_items(lists)) out.push_back(std::stoi(item));
  return out;
}

const CLI::Validator kTileSide(
    [](std::string& s) {
      // A whole number first, as every other number is read ("016" is 16), then one of the sides.
      const CLI::Validator number = whole_number_in(0, 128);
      std::string decimal = s;
      const bool listed = number(decimal).empty() &&
                          (decimal == "0" || decimal == "16" || decimal == "32" || decimal == "64" || decimal == "128");
      if (!listed) return "'" + s + "' is not 0, 16, 32, 64 or 128";
      s = decimal;
      return std::string();
    },
    "{0,16,32,64,128}", "tile side");

const CLI::Validator kNotEmpty([](std::string& s) { return s.empty() ? std::string("must not be empty") : std::string(); },
                               "NOT EMPTY", "not empty");

ShadingMode shading_mode(const std::string& name, ShadingMode otherwise) {
  return parse_shading(name).value_or(otherwise);
}

RenderSettings CommonOptions::settings(ShadingMode scene_default) const {
  RenderSettings s;
  s.shading = shading_mode(shading, scene_default);
  s.primitives = primitives == "wireframe" ? PrimitiveMode::Wireframe
                 : primitives == "points"  ? PrimitiveMode::Points
                                           : PrimitiveMode::Triangles;
  s.cull = cull == "none" ? CullMode::None : cull == "front" ? CullMode::Front : CullMode::Back;
  s.bilinear = bilinear;
  return s;
}

RendererConfig CommonOptions::renderer_config() const {
  RendererConfig c;
  if (backend == "auto") {
    c.backend = best_backend();
  } else {
    const auto b = parse_backend(backend);
    // (Usage errors, as the parse's own: exit status 2.)
    if (!b) throw CLI::ValidationError("--backend", "unknown backend '" + backend + "'");
    if (!backend_supported(*b)) {
      throw CLI::ValidationError("--backend", "backend " + backend + " is not supported by this CPU (it has: " + cpu_isa_summary() + ")");
    }
    c.backend = *b;
  }
  c.threads = threads;
  c.tile_size = tile_size;
  return c;
}

Projection CommonOptions::projection_kind() const {
  return projection == "ortho" ? Projection::Orthographic : Projection::Perspective;
}

namespace {

// A side of --size: decimal digits only (no sign, space or exponent: sscanf's %d took " 64" and
// "+64", and wrapped 4294967360 round to 64). A longer number than any side is out of range, as
// 99999 is, not malformed.
std::optional<long long> parse_side(std::string_view text) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string_view::npos) return std::nullopt;
  text.remove_prefix(std::min(text.find_first_not_of('0'), text.size()));
  if (text.size() > 9) return kMaxFrameSide + 1LL;
  long long side = 0;
  for (char c : text) side = side * 10 + (c - '0');
  return side;
}

}  // namespace

void parse_size(const std::string& text, int& width, int& height) {
  const std::size_t x = text.find_first_of("xX");
  const auto w = x == std::string::npos ? std::nullopt : parse_side(std::string_view(text).substr(0, x));
  const auto h = x == std::string::npos ? std::nullopt : parse_side(std::string_view(text).substr(x + 1));
  if (!w || !h) throw CLI::ValidationError("--size", "expected WxH, e.g. 1920x1080, got '" + text + "'");
  if (*w < 1 || *h < 1 || *w > kMaxFrameSide || *h > kMaxFrameSide) {
    throw CLI::ValidationError("--size", text + " is outside 1x1 .. " + std::to_string(kMaxFrameSide) + "x" + std::to_string(kMaxFrameSide));
  }
  width = static_cast<int>(*w);
  height = static_cast<int>(*h);
}

void print_stats(const FrameStats& s, std::FILE* to, bool last_of_several) {
  std::fprintf(to,
      "triangles: %llu submitted, %llu culled (instance), %llu back-facing, %llu outside, %llu clipped, "
      "%llu invalid, %llu degenerate, %llu empty, %llu drawn\n"
      "setup: %llu screen triangles, %llu bin entries (%llu whole tiles); pixels: %llu covered, %llu shaded; %llu wireframe edges\n",
      (unsigned long long)s.triangles_submitted, (unsigned long long)s.culled_instance, (unsigned long long)s.culled_backface,
      (unsigned long long)s.culled_outside, (unsigned long long)s.clipped, (unsigned long long)s.dropped_invalid,
      (unsigned long long)s.dropped_degenerate, (unsigned long long)s.dropped_empty, (unsigned long long)s.drawn,
      (unsigned long long)s.screen_triangles, (unsigned long long)s.bin_entries, (unsigned long long)s.full_tile_entries,
      (unsigned long long)s.pixels_covered, (unsigned long long)s.pixels_shaded, (unsigned long long)s.lines_drawn);
  const std::string title = "stages (ms, " + std::string(last_of_several ? "last frame, " : "") +
                            (s.banded ? "banded, " : "") + count_of(s.threads, "thread") + "):";
  print_stages(title.c_str(), s.stages, to);
}

void print_stages(const char* title, const StageTimes& t, std::FILE* to) {
  char band[64] = "";
  if (t.band_start > 0) std::snprintf(band, sizeof band, ", band start %.3f", t.band_start);
  std::fprintf(to, "%s prepare %.3f%s, vertex %.3f, primitive %.3f, raster %.3f, lines %.3f\n", title, t.prepare, band,
               t.vertex, t.primitive, t.raster, t.lines);
}

}  // namespace tr::cli
