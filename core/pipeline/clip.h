#pragma once
// Clipping in homogeneous clip space (OpenGL conventions: -w <= x, y, z <= w).
#include <cstdint>

#include <glm/glm.hpp>

namespace tr {

inline constexpr int kMaxVaryings = 11;

struct ClipVertex {
  glm::vec4 pos;
  float var[kMaxVaryings];
};

// Plane bits of an outcode. The view planes (x, y at +-w) only reject; clipping uses near, far and
// the guard-band planes (x, y at +-g*w), which keep snapped coordinates inside the fixed-point range.
enum : uint32_t {
  kOutLeft = 1u << 0, kOutRight = 1u << 1, kOutBottom = 1u << 2, kOutTop = 1u << 3,
  kOutNear = 1u << 4, kOutFar = 1u << 5,
  kOutGuardLeft = 1u << 6, kOutGuardRight = 1u << 7, kOutGuardBottom = 1u << 8, kOutGuardTop = 1u << 9,
  kOutView = kOutLeft | kOutRight | kOutBottom | kOutTop | kOutNear | kOutFar,
  kOutClip = kOutNear | kOutFar | kOutGuardLeft | kOutGuardRight | kOutGuardBottom | kOutGuardTop,
};

struct GuardBand {
  float gx = 1.0f, gy = 1.0f;  // guard planes at x = +-gx * w, y = +-gy * w
};
GuardBand guard_band_for(int width, int height);

inline uint32_t outcode(const glm::vec4& p, const GuardBand& g) {
  // The distances of clip.cpp's plane_distance(), written out: this runs once per vertex per frame.
  const float gw = g.gx * p.w, hw = g.gy * p.w;
  return (p.x + p.w < 0.0f ? kOutLeft : 0u) | (p.w - p.x < 0.0f ? kOutRight : 0u) |
         (p.y + p.w < 0.0f ? kOutBottom : 0u) | (p.w - p.y < 0.0f ? kOutTop : 0u) |
         (p.z + p.w < 0.0f ? kOutNear : 0u) | (p.w - p.z < 0.0f ? kOutFar : 0u) |
         (p.x + gw < 0.0f ? kOutGuardLeft : 0u) | (gw - p.x < 0.0f ? kOutGuardRight : 0u) |
         (p.y + hw < 0.0f ? kOutGuardBottom : 0u) | (hw - p.y < 0.0f ? kOutGuardTop : 0u);
}

// Clips the triangle a, b, c against every plane in `planes` (kOutClip bits). Writes the resulting
// convex polygon (0 or 3..9 vertices) to out and returns its vertex count. Each intersection is
// computed from the inside vertex towards the outside one, so an edge shared by two triangles is
// cut at bit-identical points whichever triangle is clipped (no cracks along clip planes). When
// original_edges is given, original_edges[k] tells whether the edge from out[k] to the next vertex
// is part of an edge of the triangle (the others run along a clip plane): the wireframe's edges.
// `exact`, when given, holds the three vertices' clip positions computed in doubles (the same
// matrix and model positions): the cuts are made from them. Rounded to floats, the clip positions of
// vertices far out had put a cut near the eye off by many clip units (a tilted triangle 1e8 across
// vanished); the vertices that stay keep their float positions.
int clip_triangle(const ClipVertex& a, const ClipVertex& b, const ClipVertex& c, uint32_t planes,
                  const GuardBand& g, int varying_count, ClipVertex* out, bool* original_edges = nullptr,
                  const glm::dvec4* exact = nullptr);
inline constexpr int kMaxClipVertices = 9;

}  // namespace tr
