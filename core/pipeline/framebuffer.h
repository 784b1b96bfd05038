#pragma once
// The render target: RGBA8 colour and float depth, rows padded to whole SIMD groups.
#include <cstdint>
#include <utility>
#include <vector>

#include "../util/aligned_buffer.h"

namespace tr {

// Largest frame side we accept. 8192 x 8192 is 512 MiB of colour + depth; beyond that a typo in
// --size would exhaust memory instead of giving a clear error.
inline constexpr int kMaxFrameSide = 8192;
// Rows are padded to a multiple of this many pixels (one AVX-512 register of 32-bit lanes) so that
// a vector group never crosses the end of a row and never needs a scalar tail.
inline constexpr int kRowAlignPixels = 16;
// The allocation also has whole groups of this many rows (the SIMD kernels shade small triangles
// in 4-row blocks; rows past the frame's height are padding that nothing shows).
inline constexpr int kRowGroupRows = 4;

// Packed colour: R in the low byte, then G, B, A (the byte order of an RGBA8 image in memory).
inline constexpr uint32_t pack_rgba(uint32_t r, uint32_t g, uint32_t b, uint32_t a = 255) {
  return r | (g << 8) | (b << 16) | (a << 24);
}
inline constexpr uint32_t red_of(uint32_t c) { return c & 0xff; }
inline constexpr uint32_t green_of(uint32_t c) { return (c >> 8) & 0xff; }
inline constexpr uint32_t blue_of(uint32_t c) { return (c >> 16) & 0xff; }

// A read-only view of RGBA8 pixels (packed as above), rows `stride` pixels apart. The presenter and
// the PNG writer take this, so they work on any pixel source, not only a Framebuffer.
struct ImageView {
  const uint32_t* pixels = nullptr;
  int width = 0, height = 0, stride = 0;
  uint32_t at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * stride + x]; }
};

class Framebuffer {
 public:
  Framebuffer() = default;
  // Throws std::invalid_argument for sizes outside 1..kMaxFrameSide.
  Framebuffer(int width, int height) { resize(width, height); }
  // A moved-from framebuffer is empty (0 x 0), as a default-constructed one (it had kept its size
  // without its buffers).
  Framebuffer(Framebuffer&& o) noexcept { *this = std::move(o); }
  Framebuffer& operator=(Framebuffer&& o) noexcept;
  void resize(int width, int height);

  int width() const { return width_; }
  int height() const { return height_; }
  int stride() const { return stride_; }  // in pixels

  // Mutable access forgets which tiles are known to be clear (see clean_tiles), since the caller may
  // write anything; reading through the const accessors does not.
  uint32_t* color_row(int y) {
    forget_clean_tiles();
    return color_.data() + static_cast<std::size_t>(y) * stride_;
  }
  const uint32_t* color_row(int y) const { return color_.data() + static_cast<std::size_t>(y) * stride_; }
  float* depth_row(int y) {
    forget_clean_tiles();
    return depth_.data() + static_cast<std::size_t>(y) * stride_;
  }
  const float* depth_row(int y) const { return depth_.data() + static_cast<std::size_t>(y) * stride_; }
  ImageView view() const { return {color_.data(), width_, height_, stride_}; }
  uint32_t pixel(int x, int y) const { return color_row(y)[x]; }
  float depth(int x, int y) const { return depth_row(y)[x]; }

  // Overdraw counting: how many fragments passed coverage at each pixel. Off by default; when on,
  // every backend increments it for each covered pixel (whether or not the depth test passes).
  // (Asked for before the framebuffer has a size, it takes effect at the first resize.)
  void enable_overdraw(bool on);
  bool overdraw_enabled() const { return overdraw_on_; }
  uint32_t* overdraw_row(int y) {
    forget_clean_tiles();
    return overdraw_enabled() ? overdraw_.data() + static_cast<std::size_t>(y) * stride_ : nullptr;
  }
  // (x, y) inside the frame, as for pixel(); 0 while counting is off (it had read through null).
  uint32_t overdraw(int x, int y) const {
    return overdraw_enabled() ? overdraw_[static_cast<std::size_t>(y) * stride_ + x] : 0;
  }

  // Whole-frame clear (the tiled renderer clears per tile instead; this is for tools and tests).
  void clear(uint32_t color, float depth = 0.0f);

  // For the renderer. A tile that no triangle touched in the last frame holds exactly the clear
  // state (colour, depth 0, overdraw 0); if no triangle touches it this frame either, rewriting it
  // would only cost memory bandwidth (a 1080p frame is 16 MiB of colour and depth). clean_tiles
  // returns one flag per tile for this tile size and clear colour, all false when either changed
  // or the buffers were written through anything but the renderer's own pointers below.
  std::vector<uint8_t>& clean_tiles(int tile_size, int tile_count, uint32_t clear_color);
  void forget_clean_tiles() { clean_valid_ = false; }
  uint32_t* renderer_color() { return color_.data(); }
  float* renderer_depth() { return depth_.data(); }
  uint32_t* renderer_overdraw() { return overdraw_enabled() ? overdraw_.data() : nullptr; }

 private:
  int width_ = 0, height_ = 0, stride_ = 0;
  AlignedBuffer<uint32_t> color_;
  AlignedBuffer<float> depth_;
  AlignedBuffer<uint32_t> overdraw_;
  std::vector<uint8_t> clean_;
  bool overdraw_on_ = false;
  bool clean_valid_ = false;
  int clean_tile_size_ = 0;
  uint32_t clean_color_ = 0;
};

}  // namespace tr
