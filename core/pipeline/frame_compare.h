#pragma once
// Whether two frames are the same image, byte for byte: the colour buffers and the bits of the
// depth buffers over the visible width x height (the rows' padding is not part of the image). The
// contract every SIMD backend keeps with the scalar reference; `tilerast check` and the backend
// tests report through this.
#include <cstdint>
#include <string>

#include "framebuffer.h"

namespace tr {

struct FrameDifference {
  bool sizes_differ = false;
  uint64_t color_pixels = 0;  // pixels whose colour differs
  uint64_t depth_pixels = 0;  // pixels whose depth differs in any bit
  // The first differing pixel in row order, and what each frame has there.
  int x = -1, y = -1;
  uint32_t ref_color = 0, got_color = 0;
  float ref_depth = 0.0f, got_depth = 0.0f;

  bool identical() const { return !sizes_differ && color_pixels == 0 && depth_pixels == 0; }
  // Empty when identical; otherwise one line: the first difference and how many pixels differ.
  std::string describe() const;
};

FrameDifference compare_frames(const Framebuffer& ref, const Framebuffer& got);

}  // namespace tr
