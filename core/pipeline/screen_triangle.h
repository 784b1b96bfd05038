#pragma once
// The compact triangle that setup hands to binning and rasterization. It holds only what the
// raster stage reads: snapped vertices, the pixel bounding box and the attribute planes.
#include <cstdint>

#include "fixed_point.h"

namespace tr {

// An attribute plane over the triangle's pixels. At pixel (x, y), with (ox, oy) the triangle's
// bounding-box origin (bx0, by0):
//   fy = float(y - oy) + 0.5f;  row = c + dy * fy;      (once per row)
//   fx = float(x - ox) + 0.5f;  value = row + dx * fx;  (per pixel)
// Every backend evaluates exactly these IEEE operations in this order, so values are bit-identical.
struct Plane {
  float c, dx, dy;
};

inline float plane_row(const Plane& p, int y, int oy) { return p.c + p.dy * (static_cast<float>(y - oy) + 0.5f); }

struct alignas(16) ScreenTriangle {
  int32_t x[3], y[3];            // snapped 24.8 fixed point; v0 = the minimum (y, x); winding kept
  int16_t bx0, by0, bx1, by1;    // [bx0, bx1) x [by0, by1): the pixels whose centres may be covered, clamped to the frame
  uint16_t draw;                 // index of the DrawState this triangle uses
  uint8_t plane_count;           // attribute planes that follow this header
  uint8_t flags;                 // the kTri* size flags below, set by setup
  Plane depth;                   // 1/w (perspective) or 1 - z01 (orthographic); larger is closer
  // followed by plane_count Planes (layout in DrawState)

  const Plane* planes() const { return reinterpret_cast<const Plane*>(this + 1); }
  Plane* planes() { return reinterpret_cast<Plane*>(this + 1); }
};
static_assert(sizeof(ScreenTriangle) == 48);

// ScreenTriangle::flags, the size flags: where v1 and v2 lie from v0 (the topmost vertex), by which
// the SIMD raster chooses how to walk a triangle (simd/kernel.inl; the scalar reference ignores
// them). Setup finds them once a triangle (setup_triangle, and the four-lane setup_quad, which must
// agree), instead of every tile a triangle is drawn in finding them again (about 40 instructions
// each time).
// kTriNear: v1 and v2 lie within kNearExtent fixed-point units (64 pixels) of v0 in x and at most
// that far below it, so the edge functions over its box fit 32 bits (the block walk's SmallEdges).
inline constexpr uint8_t kTriNear = 1;
inline constexpr uint8_t kTriNear16 = 2;       // the same within kNear16Extent (16 pixels)
inline constexpr uint8_t kTriArea256 = 4;       // kTriNear, and an area of at most 256 pixels
inline constexpr uint8_t kTriPositiveArea = 8;  // kTriNear, and signed_area2 > 0 (clockwise in the image)
inline constexpr uint8_t kTriNear32 = 16;       // the same within kNear32Extent (32 pixels)
inline constexpr uint8_t kTriArea512 = 32;      // kTriNear, and an area of at most 512 pixels
inline constexpr int32_t kNearExtent = 64 * kSubpixelOne, kNear16Extent = 16 * kSubpixelOne, kNear32Extent = 32 * kSubpixelOne;
// Those areas as signed_area2 measures them (twice the area, in fixed point).
inline constexpr int64_t kArea256Area2 = 2 * 256 * kSubpixelOne * kSubpixelOne, kArea512Area2 = 2 * 512 * kSubpixelOne * kSubpixelOne;

// Bytes one triangle with `plane_count` attribute planes occupies in an arena (16-byte granules).
inline constexpr uint32_t screen_triangle_bytes(int plane_count) {
  return (static_cast<uint32_t>(sizeof(ScreenTriangle)) + 12u * plane_count + 15u) & ~15u;
}
inline constexpr int kMaxAttributePlanes = 11;

}  // namespace tr
