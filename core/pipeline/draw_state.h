#pragma once
// Everything the raster stage needs to shade one draw (one instance x material), resolved once per
// frame so the pixel loops read plain numbers. Plain data only: SIMD kernels include this header.
#include <cstdint>
#include <optional>
#include <string_view>

namespace tr {

enum class ShadingMode : uint8_t { Unlit, Flat, Gouraud, Phong };

// "unlit", "flat", "gouraud", "phong", and back (nullopt for any other name). Out of line
// (draw_state.cpp): SIMD translation units include this header with their own flags.
const char* shading_name(ShadingMode m);
std::optional<ShadingMode> parse_shading(std::string_view name);

// How a draw fetches its base colour (a compile-time parameter of the pixel loops).
enum class TexFilter : uint8_t { None, Nearest, Bilinear };

inline constexpr int kMaxLights = 8;  // of each kind; more are refused when the frame is prepared

struct DrawState {
  ShadingMode mode = ShadingMode::Phong;
  bool textured = false;
  bool perspective = true;     // attribute planes hold a/w and need the per-pixel 1/(1/w)
  bool bilinear = false;       // texture filter (nearest otherwise)

  TexFilter filter() const { return !textured ? TexFilter::None : bilinear ? TexFilter::Bilinear : TexFilter::Nearest; }

  // Texture (textured draws): texels RGBA8, row 0 = top of the image; v = 0 samples the bottom row.
  const uint32_t* texels = nullptr;
  int32_t tex_w = 0, tex_h = 0;
  float tex_wf = 0.0f, tex_hf = 0.0f;  // the same as floats

  // Untextured base colour in [0, 1], and packed for unlit draws.
  float base[3] = {0.0f, 0.0f, 0.0f};
  uint32_t base_packed = 0;

  // Lighting, world space (Phong per pixel; Flat and Gouraud fold it into planes at setup).
  float ambient[3] = {0.0f, 0.0f, 0.0f};
  int32_t dir_count = 0;
  float dir[kMaxLights][3] = {};        // unit vectors towards each light
  float dir_scale[kMaxLights][3] = {};  // intensity * colour
  int32_t point_count = 0;
  float point_pos[kMaxLights][3] = {};
  float point_scale[kMaxLights][3] = {};

  // Plane layout (index into ScreenTriangle::planes(), -1 when absent).
  int8_t uv_plane = -1;      // u, v           (textured)
  int8_t normal_plane = -1;  // nx, ny, nz     (Phong)
  int8_t light_plane = -1;   // kr, kg, kb     (Gouraud: three planes, interpolated; Flat: one "plane"
                             //                 holding the face's three factors in c, dx and dy)
  int8_t world_plane = -1;   // wx, wy, wz     (Phong with point lights)
  int8_t plane_count = 0;
};

}  // namespace tr
