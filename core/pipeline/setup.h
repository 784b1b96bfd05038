#pragma once
// Projection, snapping and triangle setup: clip-space vertices in, a ScreenTriangle out.
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

#include "fixed_point.h"
#include "screen_triangle.h"

namespace tr {

struct Viewport {
  int width = 1, height = 1;
};

// A vertex after the divide by w and the viewport, snapped to 24.8 fixed point (row 0 at the top).
struct ProjectedVertex {
  int32_t x, y;
  float depth;  // 1/w (perspective) or 1 - z01 (orthographic): larger is closer
  float inv_w;  // 1/w (1 under an orthographic projection)
};

// Requires a finite position with w > 0 inside the guard band (the clipper guarantees it).
// Inside the guard band a projected coordinate is within kGuardBandPixels + kMaxFrameSide (24,576)
// pixels of the origin. Beyond this bound (w at or near 0, denormals, rounding at the guard planes
// of a degenerate camera) the vertex is unusable and snapping it could overflow 32 bits.
inline constexpr float kMaxProjectedPixels = 32768.0f;

inline bool projection_in_range(const ProjectedVertex& v) { return v.x != INT32_MIN && v.y != INT32_MIN; }

// Snaps the vertex; a coordinate out of range (or NaN) gives INT32_MIN, see projection_in_range.
inline ProjectedVertex project_vertex(const glm::vec4& clip, const Viewport& vp, bool perspective) {
  const float inv_w = 1.0f / clip.w;
  const float nx = clip.x * inv_w, ny = clip.y * inv_w, nz = clip.z * inv_w;
  const float sx = (nx * 0.5f + 0.5f) * static_cast<float>(vp.width);
  const float sy = (0.5f - ny * 0.5f) * static_cast<float>(vp.height);
  ProjectedVertex v;
  const bool in_range = std::fabs(sx) < kMaxProjectedPixels && std::fabs(sy) < kMaxProjectedPixels;  // false for NaN
  v.x = in_range ? static_cast<int32_t>(std::lrint(sx * static_cast<float>(kSubpixelOne))) : INT32_MIN;
  v.y = in_range ? static_cast<int32_t>(std::lrint(sy * static_cast<float>(kSubpixelOne))) : INT32_MIN;
  v.inv_w = perspective ? inv_w : 1.0f;
  v.depth = perspective ? inv_w : 1.0f - (nz * 0.5f + 0.5f);
  return v;
}

enum class CullMode : uint8_t { Back, Front, None };

enum class SetupResult : uint8_t { Ok, Backface, Degenerate, Empty };

// Twice the signed area in pixel fixed point, y down: negative = counter-clockwise in the image,
// which is front-facing (SCENES.md).
inline int64_t signed_area2(const int32_t x[3], const int32_t y[3]) {
  return (int64_t(x[1]) - x[0]) * (int64_t(y[2]) - y[0]) - (int64_t(x[2]) - x[0]) * (int64_t(y[1]) - y[0]);
}

// The size flags of a triangle whose v1 and v2 reach `reach` fixed-point units from v0 (the most
// of |x_i - x_0| and y_i - y_0, v0 being the topmost vertex), `area2` its signed_area2.
inline uint8_t triangle_size_flags(int32_t reach, int64_t area2) {
  const unsigned flags = kTriNear | (reach <= kNear16Extent ? kTriNear16 : 0u) | (reach <= kNear32Extent ? kTriNear32 : 0u) |
                         (area2 <= kArea256Area2 && -area2 <= kArea256Area2 ? kTriArea256 : 0u) |
                         (area2 <= kArea512Area2 && -area2 <= kArea512Area2 ? kTriArea512 : 0u) |
                         (area2 > 0 ? kTriPositiveArea : 0u);
  return static_cast<uint8_t>(reach <= kNearExtent ? flags : 0u);
}

struct SetupInput {
  ProjectedVertex v[3];
  const float* var[3];  // varying_count floats per vertex (attribute values, not yet divided by w)
  // signed_area2 of v when the caller has taken it (and culled by it); 0: setup takes it.
  int64_t area2 = 0;
};

struct SetupParams {
  Viewport viewport;
  CullMode cull = CullMode::Back;
  bool perspective = true;
  int varying_count = 0;        // planes made from varyings
  const float* constant = nullptr;  // when set, one more plane holding these 3 values (flat lighting)
  uint16_t draw = 0;
};

// Setup drops a triangle whose box has at most kProbedCentres pixel centres when it covers none of
// them. A triangle that small often covers none (a sliver passing between them): 38% of the
// sphere-1m and of the spot-console triangles with such a box (a seventh and a quarter of all their
// triangles that reach setup). Caught in setup, such a triangle costs no planes, arena, bin entry
// or raster work; larger boxes rarely come out empty, and testing them costs more than it saves.
inline constexpr int kProbedCentres = 4;
// Whether triangle t (its header: vertices and box written) covers none of the `centres` pixel
// centres of its box of `box_width` columns, by the coverage definition (make_edge_functions).
bool covers_no_centre(const ScreenTriangle& t, int box_width, int centres);

// Builds the triangle at `out` (room for screen_triangle_bytes(varying_count + 1)). Rotates the
// vertices so that v0 is the minimum (y, x), which makes coverage and every attribute plane
// independent of which vertex the triangle was given first.
SetupResult setup_triangle(const SetupInput& in, const SetupParams& p, ScreenTriangle* out);

}  // namespace tr
