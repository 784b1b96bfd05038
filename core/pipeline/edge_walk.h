#pragma once
// The exact scanline walk shared by every backend: for each pixel row of a triangle, the span of
// pixel centres it covers, from integer edge stepping on the snapped vertices.
//
// The triangle is walked as a flat-bottom upper half and a flat-top lower half, but without a split
// vertex: the long edge (top -> bottom) is one side throughout, and the other side switches from the
// top -> middle edge to the middle -> bottom edge at the first row whose centre is at or below the
// middle vertex. Every x is an exact rational intercept reduced with an integer DDA, so no rounding
// happens anywhere and the covered set equals the edge-function definition with the top-left rule.
//
// Functions here are `static inline` on purpose: SIMD translation units include this header with
// their own -m flags, and internal linkage keeps the linker from merging an AVX-512 copy into the
// baseline code. They are also always inlined: in the large SIMD kernels GCC 12 called
// scanline_walk_start and scanline_walk_next out of line (the scalar reference inlined them), and
// the walk then lived in memory instead of registers. Inlined: unlit Fillrate/avx2 px:100 9.90 ->
// 9.17 ms, px:500 5.12 -> 4.61 (avx512 9.52 -> 8.80, 4.82 -> 4.27; one thread, 3 rounds).
#include <cstdint>

#include "fixed_point.h"
#include "screen_triangle.h"

namespace tr {

// x_first(row) = ceil(N / D) for N = (xa - 128) * dy + (256 * row + 128 - ya) * dx, D = 256 * dy:
// the first pixel whose centre is at or right of the edge on that row. Kept as N = q * D + r with
// 0 <= r < D and advanced by N += 256 * dx per row. |N| < 2^50 (see fixed_point.h).
struct EdgeDda {
  int64_t q, r, d, step_q, step_r;
};

static inline __attribute__((always_inline)) void edge_dda_init(EdgeDda& e, int32_t xa, int32_t ya, int32_t xb, int32_t yb,
                                                                int32_t row) {
  const int64_t dy = int64_t(yb) - ya, dx = int64_t(xb) - xa;
  const int64_t n = (int64_t(xa) - kSubpixelHalf) * dy + (pixel_centre_fixed(row) - ya) * dx;
  e.d = dy * kSubpixelOne;
  e.q = floor_div(n, e.d);
  e.r = n - e.q * e.d;
  const int64_t s = dx * kSubpixelOne;
  e.step_q = floor_div(s, e.d);
  e.step_r = s - e.step_q * e.d;
}

static inline __attribute__((always_inline)) int32_t edge_dda_x(const EdgeDda& e) {
  return static_cast<int32_t>(e.q + (e.r != 0));
}

static inline __attribute__((always_inline)) void edge_dda_step(EdgeDda& e) {
  e.q += e.step_q;
  e.r += e.step_r;
  if (e.r >= e.d) {
    e.r -= e.d;
    ++e.q;
  }
}

// The walk's state. One DDA stands for the short side: the top -> middle edge, replaced by the
// middle -> bottom edge when the walk reaches mid_row. (Not a choice between two DDAs per row: with
// only direct uses the compiler keeps the state in registers instead of on the stack, which took the
// walk from about 49 to 37 instructions a row, callgrind, FillrateShaded/avx2/px:500.)
struct ScanlineWalk {
  int32_t mid, bot;       // vertex indices sorted by (y, x); the top is v0
  bool mid_left;          // the short edges bound the span on the left
  int32_t mid_row;        // first row using the middle -> bottom edge
  int32_t row;            // the row the DDAs currently stand on
  EdgeDda lng, sht;       // the long edge, the short side
};

// The first row a triangle covers (its rows end at first_centre_at_or_after of its lowest y).
static inline __attribute__((always_inline)) int32_t triangle_first_row(const ScreenTriangle& t) {
  return first_centre_at_or_after(t.y[0]);  // v0 is the topmost vertex
}

// Which vertex is the middle one and which the bottom one, which side the short edges bound, and
// the first row of the lower short edge: the walk's frame, shared with the SIMD backends' spans
// (simd/kernel.inl, row_spans).
struct TriangleSides {
  int32_t mid, bot;
  bool mid_left;
  int32_t mid_row;
};
static inline __attribute__((always_inline)) TriangleSides triangle_sides(const ScreenTriangle& t) {
  // v0 is the minimum (y, x) already; order v1, v2.
  const bool swap = (t.y[2] < t.y[1]) || (t.y[2] == t.y[1] && t.x[2] < t.x[1]);
  TriangleSides s;
  s.mid = swap ? 2 : 1;
  s.bot = swap ? 1 : 2;
  const int64_t xt = t.x[0], yt = t.y[0], xm = t.x[s.mid], ym = t.y[s.mid], xb = t.x[s.bot], yb = t.y[s.bot];
  s.mid_left = (xb - xt) * (ym - yt) - (xm - xt) * (yb - yt) > 0;
  s.mid_row = first_centre_at_or_after(ym);
  return s;
}

// The walk of t standing on `row`. (Returned by value: callers keep it in registers.)
static inline __attribute__((always_inline)) ScanlineWalk scanline_walk_start(const ScreenTriangle& t, int32_t row) {
  ScanlineWalk w{};
  const TriangleSides sides = triangle_sides(t);
  w.mid = sides.mid;
  w.bot = sides.bot;
  w.mid_left = sides.mid_left;
  w.mid_row = sides.mid_row;
  const int64_t ym = t.y[w.mid], yb = t.y[w.bot];
  w.row = row;
  edge_dda_init(w.lng, t.x[0], t.y[0], t.x[w.bot], t.y[w.bot], row);
  if (row < w.mid_row) {
    edge_dda_init(w.sht, t.x[0], t.y[0], t.x[w.mid], t.y[w.mid], row);
  } else if (yb > ym) {
    // The lower edge starts when the walk reaches mid_row (when it is horizontal there are no rows
    // from mid_row on, and it is never used).
    edge_dda_init(w.sht, t.x[w.mid], t.y[w.mid], t.x[w.bot], t.y[w.bot], row);
  }
  return w;
}

// Span [x_begin, x_end) of the current row; may be empty (x_end <= x_begin).
static inline __attribute__((always_inline)) void scanline_walk_span(const ScanlineWalk& w, int32_t& x_begin,
                                                                     int32_t& x_end) {
  const int32_t xl = edge_dda_x(w.lng);
  const int32_t xs = edge_dda_x(w.sht);
  x_begin = w.mid_left ? xs : xl;
  x_end = w.mid_left ? xl : xs;
}

static inline __attribute__((always_inline)) void scanline_walk_next(ScanlineWalk& w, const ScreenTriangle& t) {
  edge_dda_step(w.lng);
  ++w.row;
  if (w.row != w.mid_row) {
    edge_dda_step(w.sht);
  } else if (t.y[w.bot] > t.y[w.mid]) {
    edge_dda_init(w.sht, t.x[w.mid], t.y[w.mid], t.x[w.bot], t.y[w.bot], w.row);
  }
}

}  // namespace tr
