#pragma once
// Edge functions of a snapped triangle with the top-left rule folded in: pixel (x, y) is covered
// exactly when a[i] * X + b[i] * Y + c[i] >= 0 for all three edges, X and Y the fixed-point centre.
// Binning uses them to classify tiles; the tests use them as the brute-force coverage definition
// that the scanline walk must reproduce.
#include <cstdint>

#include "fixed_point.h"
#include "screen_triangle.h"

namespace tr {

struct EdgeFunctions {
  int64_t a[3], b[3], c[3];

  int64_t eval(int i, int64_t px, int64_t py) const { return a[i] * px + b[i] * py + c[i]; }
  bool covers_pixel(int x, int y) const {
    const int64_t px = pixel_centre_fixed(x), py = pixel_centre_fixed(y);
    return eval(0, px, py) >= 0 && eval(1, px, py) >= 0 && eval(2, px, py) >= 0;
  }
};

// Works for either winding. A centre exactly on an edge belongs to the triangle when the edge is a
// left edge (the interior lies to its right, +x) or a top edge (horizontal, interior below, +y).
static inline EdgeFunctions make_edge_functions(const int32_t x[3], const int32_t y[3]) {
  const int64_t area2 = (int64_t(x[1]) - x[0]) * (int64_t(y[2]) - y[0]) - (int64_t(x[2]) - x[0]) * (int64_t(y[1]) - y[0]);
  const int64_t s = area2 > 0 ? 1 : -1;  // sign that makes the interior positive
  EdgeFunctions e;
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const int64_t dx = int64_t(x[j]) - x[i], dy = int64_t(y[j]) - y[i];
    e.a[i] = -s * dy;
    e.b[i] = s * dx;
    const bool top_left = dy != 0 ? e.a[i] > 0 : e.b[i] > 0;
    e.c[i] = s * (dy * x[i] - dx * y[i]) - (top_left ? 0 : 1);
  }
  return e;
}

}  // namespace tr
