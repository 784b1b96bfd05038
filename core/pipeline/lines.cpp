#include "pipeline/lines.h"

#include <algorithm>
#include <cstdlib>

#include "pipeline/fixed_point.h"

namespace tr {

// The pixels are those of the usual integer Bresenham walk (err = dx - dy, stepping x when
// 2 err >= -dy and y when 2 err <= dx), in closed form: along the major axis (the longer of the
// two, x on a tie) pixel j is at major0 + j, and the minor coordinate is
//     minor0 + floor((2 j d_minor + d_major) / (2 d_major)),
// which a test checks against the walk itself, line by line. So only the part of the line whose
// major coordinate lies inside the frame is walked, with 128-bit arithmetic for its start (ends
// INT_MIN and INT_MAX apart had been walked pixel by pixel, four billion steps, 2.6 s).
uint64_t draw_line(Framebuffer& fb, int32_t x0, int32_t y0, int32_t x1, int32_t y1, uint32_t color) {
  const int64_t w = fb.width(), h = fb.height();
  // Both ends beyond the same side: nothing to draw.
  if ((x0 < 0 && x1 < 0) || (y0 < 0 && y1 < 0) || (x0 >= w && x1 >= w) || (y0 >= h && y1 >= h)) return 0;
  const bool x_major = std::llabs(int64_t(x1) - x0) >= std::llabs(int64_t(y1) - y0);
  const int64_t a0 = x_major ? x0 : y0, a1 = x_major ? x1 : y1;  // major axis
  const int64_t b0 = x_major ? y0 : x0, b1 = x_major ? y1 : x1;  // minor axis
  const int64_t major_len = x_major ? w : h, minor_len = x_major ? h : w;
  const int64_t d_major = std::llabs(a1 - a0), d_minor = std::llabs(b1 - b0);
  const int64_t s_major = a0 <= a1 ? 1 : -1, s_minor = b0 <= b1 ? 1 : -1;
  // The steps j in [0, d_major] whose major coordinate a0 + s_major j is in [0, major_len).
  int64_t j_begin = 0, j_end = d_major;  // inclusive
  if (s_major > 0) {
    j_begin = std::max<int64_t>(j_begin, -a0);
    j_end = std::min<int64_t>(j_end, major_len - 1 - a0);
  } else {
    j_begin = std::max<int64_t>(j_begin, a0 - (major_len - 1));
    j_end = std::min<int64_t>(j_end, a0);
  }
  if (j_begin > j_end) return 0;
  // The minor offset at j_begin, and the remainder that steps it: num = 2 j d_minor + d_major
  // modulo 2 d_major (for a single pixel, d_major = 0, the offset is 0).
  int64_t offset = 0, num = 0;
  const int64_t den = 2 * d_major;
  if (d_major > 0) {
    const __int128 n = __int128(2) * j_begin * d_minor + d_major;
    offset = static_cast<int64_t>(n / den);
    num = static_cast<int64_t>(n % den);
  }
  uint64_t written = 0;
  for (int64_t j = j_begin; j <= j_end; ++j) {
    const int64_t a = a0 + s_major * j, b = b0 + s_minor * offset;
    if (b >= 0 && b < minor_len) {
      const int64_t x = x_major ? a : b, y = x_major ? b : a;
      fb.color_row(static_cast<int>(y))[x] = color;
      ++written;
    } else if ((s_minor > 0) == (b >= minor_len) && d_minor > 0) {
      break;  // past the frame on the minor axis, and moving away from it
    }
    num += 2 * d_minor;
    if (num >= den) {
      num -= den;
      ++offset;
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
