#include "pipeline/lines.h"

#include <cstdlib>

#include "pipeline/fixed_point.h"

namespace tr {

uint64_t draw_line(Framebuffer& fb, int32_t x0, int32_t y0, int32_t x1, int32_t y1, uint32_t color) {
  const int32_t w = fb.width(), h = fb.height();
  // Both ends beyond the same side: nothing to draw (and no long walk through empty space).
  if ((x0 < 0 && x1 < 0) || (y0 < 0 && y1 < 0) || (x0 >= w && x1 >= w) || (y0 >= h && y1 >= h)) return 0;
  const int64_t dx = std::llabs(int64_t(x1) - x0), dy = -std::llabs(int64_t(y1) - y0);
  const int32_t sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int64_t err = dx + dy;
  uint64_t written = 0;
  for (;;) {
    if (x0 >= 0 && x0 < w && y0 >= 0 && y0 < h) {
      fb.color_row(y0)[x0] = color;
      ++written;
    }
    if (x0 == x1 && y0 == y1) break;
    const int64_t e2 = 2 * err;
    if (e2 >= dy) {
      err += dy;
      x0 += sx;
    }
    if (e2 <= dx) {
      err += dx;
      y0 += sy;
    }
  }
  return written;
}

uint64_t draw_line_fixed(Framebuffer& fb, int32_t x0, int32_t y0, int32_t x1, int32_t y1, uint32_t color) {
  return draw_line(fb, x0 >> kSubpixelBits, y0 >> kSubpixelBits, x1 >> kSubpixelBits, y1 >> kSubpixelBits, color);
}

void draw_point(Framebuffer& fb, int32_t x, int32_t y, uint32_t color) {
  if (x >= 0 && x < fb.width() && y >= 0 && y < fb.height()) fb.color_row(y)[x] = color;
}

}  // namespace tr
