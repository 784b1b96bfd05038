#include "pipeline/frame_compare.h"

#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace tr {
namespace {

uint32_t bits_of(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

}  // namespace

FrameDifference compare_frames(const Framebuffer& ref, const Framebuffer& got) {
  FrameDifference d;
  if (ref.width() != got.width() || ref.height() != got.height()) {
    d.sizes_differ = true;
    return d;
  }
  const std::size_t row_bytes = static_cast<std::size_t>(ref.width()) * 4;
  for (int y = 0; y < ref.height(); ++y) {
    // Whole rows first: a matching frame costs two memcmp a row.
    if (std::memcmp(ref.color_row(y), got.color_row(y), row_bytes) == 0 &&
        std::memcmp(ref.depth_row(y), got.depth_row(y), row_bytes) == 0) {
      continue;
    }
    for (int x = 0; x < ref.width(); ++x) {
      const bool color = ref.pixel(x, y) != got.pixel(x, y);
      const bool depth = bits_of(ref.depth(x, y)) != bits_of(got.depth(x, y));
      d.color_pixels += color;
      d.depth_pixels += depth;
      if ((color || depth) && d.x < 0) {
        d.x = x;
        d.y = y;
        d.ref_color = ref.pixel(x, y);
        d.got_color = got.pixel(x, y);
        d.ref_depth = ref.depth(x, y);
        d.got_depth = got.depth(x, y);
      }
    }
  }
  return d;
}

std::string FrameDifference::describe() const {
  if (sizes_differ) return "the frame sizes differ";
  if (identical()) return {};
  char line[320];
  std::snprintf(line, sizeof line,
                "first difference at pixel (%d, %d): colour %08" PRIx32 " (reference) vs %08" PRIx32
                ", depth %08" PRIx32 " (%.9g) vs %08" PRIx32 " (%.9g); %" PRIu64 " colour and %" PRIu64
                " depth values differ",
                x, y, ref_color, got_color, bits_of(ref_depth), static_cast<double>(ref_depth), bits_of(got_depth),
                static_cast<double>(got_depth), color_pixels, depth_pixels);
  return line;
}

}  // namespace tr
