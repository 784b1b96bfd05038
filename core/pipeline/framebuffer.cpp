#include "pipeline/framebuffer.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace tr {

void Framebuffer::resize(int width, int height) {
  if (width < 1 || height < 1 || width > kMaxFrameSide || height > kMaxFrameSide) {
    throw std::invalid_argument("frame size " + std::to_string(width) + "x" + std::to_string(height) +
                                " is outside 1x1 .. " + std::to_string(kMaxFrameSide) + "x" +
                                std::to_string(kMaxFrameSide));
  }
  if (width == width_ && height == height_) return;
  forget_clean_tiles();
  width_ = width;
  height_ = height;
  stride_ = (width + kRowAlignPixels - 1) / kRowAlignPixels * kRowAlignPixels;
  // An odd number of 64-byte lines from row to row, so the rows of a tile fall in every set of a
  // cache instead of a few: 1920 pixels (7,680 bytes, 120 lines) puts 64 rows in 32 of an L1's 64
  // sets and 1024 pixels in 4, and a tile's depth rows and deferred words then no longer fit
  // together. (callgrind's cache model, 32 KiB 8-way L1: quads-64's raster, avx2, 13.6M -> 6.4M
  // L1 read misses with 1936. Timed side by side, one thread, both orders: Stage/raster/bunny and
  // sphere 2-4% faster on avx2 and avx512, the frames unchanged to 3% faster.)
  if ((stride_ / kRowAlignPixels) % 2 == 0) stride_ += kRowAlignPixels;
  const int rows = (height + kRowGroupRows - 1) / kRowGroupRows * kRowGroupRows;
  std::size_t n = static_cast<std::size_t>(stride_) * rows;
  color_.resize(n);
  depth_.resize(n);
  overdraw_.resize(overdraw_on_ ? n : 0);
}

void Framebuffer::enable_overdraw(bool on) {
  forget_clean_tiles();
  overdraw_on_ = on;
  overdraw_.resize(on ? color_.size() : 0);
}

Framebuffer& Framebuffer::operator=(Framebuffer&& o) noexcept {
  if (this == &o) return *this;
  width_ = std::exchange(o.width_, 0);
  height_ = std::exchange(o.height_, 0);
  stride_ = std::exchange(o.stride_, 0);
  color_ = std::move(o.color_);
  depth_ = std::move(o.depth_);
  overdraw_ = std::move(o.overdraw_);
  overdraw_on_ = std::exchange(o.overdraw_on_, false);
  clean_ = std::move(o.clean_);
  clean_valid_ = std::exchange(o.clean_valid_, false);
  clean_tile_size_ = o.clean_tile_size_;
  clean_color_ = o.clean_color_;
  return *this;
}

void Framebuffer::clear(uint32_t color, float depth) {
  forget_clean_tiles();
  std::size_t n = static_cast<std::size_t>(stride_) * height_;
  std::fill_n(color_.data(), n, color);
  std::fill_n(depth_.data(), n, depth);
  if (overdraw_enabled()) std::fill_n(overdraw_.data(), n, 0u);
}

}  // namespace tr

namespace tr {

std::vector<uint8_t>& Framebuffer::clean_tiles(int tile_size, int tile_count, uint32_t clear_color) {
  if (!clean_valid_ || tile_size != clean_tile_size_ || clear_color != clean_color_ ||
      clean_.size() != static_cast<std::size_t>(tile_count)) {
    clean_.assign(static_cast<std::size_t>(tile_count), 0);
    clean_tile_size_ = tile_size;
    clean_color_ = clear_color;
  }
  clean_valid_ = true;
  return clean_;
}

}  // namespace tr
