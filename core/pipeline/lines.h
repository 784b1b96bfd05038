#pragma once
// Lines and points: integer Bresenham in all octants, clipped per pixel to the frame.
#include <cstdint>

#include "framebuffer.h"

namespace tr {

// Draws the pixels of the line from pixel (x0, y0) to (x1, y1), both ends included; pixels
// outside the frame are skipped. Returns the number of pixels written.
uint64_t draw_line(Framebuffer& fb, int32_t x0, int32_t y0, int32_t x1, int32_t y1, uint32_t color);

// A line given in 24.8 fixed point: the ends are the pixels containing the snapped points.
uint64_t draw_line_fixed(Framebuffer& fb, int32_t x0, int32_t y0, int32_t x1, int32_t y1, uint32_t color);

void draw_point(Framebuffer& fb, int32_t x, int32_t y, uint32_t color);

}  // namespace tr
