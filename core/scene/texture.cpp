#include "scene/texture.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>

#include <stb/stb_image.h>

#include "pipeline/framebuffer.h"
#include "util/input_file.h"

namespace tr {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw std::runtime_error(path + ": " + reason);
}

std::string stb_reason() {
  const char* r = stbi_failure_reason();
  return r ? r : "unknown error";
}

// The size in a PNG's IHDR chunk, when path starts with a PNG signature and one.
bool png_header_size(const std::string& path, int& w, int& h) {
  unsigned char b[24];
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(b), sizeof b)) return false;
  static const unsigned char kStart[16] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  if (std::memcmp(b, kStart, sizeof kStart) != 0) return false;
  const auto be32 = [&](int at) { return (uint32_t{b[at]} << 24) | (uint32_t{b[at + 1]} << 16) | (uint32_t{b[at + 2]} << 8) | b[at + 3]; };
  // (Sides beyond int are shown as the largest int: all that matters is that they are too large.)
  w = static_cast<int>(std::min<uint32_t>(be32(16), INT32_MAX));
  h = static_cast<int>(std::min<uint32_t>(be32(20), INT32_MAX));
  return true;
}

}  // namespace

Texture load_texture(const std::string& path, std::size_t max_texels) {
  if (const std::string why = unreadable_file_reason(path, "an image"); !why.empty()) fail(path, why);

  // The header is enough to refuse an enormous image before stb allocates for it.
  int w = 0, h = 0, channels = 0;
  if (!stbi_info(path.c_str(), &w, &h, &channels)) {
    // stb refuses a PNG of over 2^30 bytes decoded in its header check, saying only "unknown image type".
    // (A PNG header of a size within the limit is refused for stb's reason; a larger one below.)
    if (!png_header_size(path, w, h) || (w <= kMaxTextureSide && h <= kMaxTextureSide)) {
      fail(path, "not a readable image (" + stb_reason() + ")");
    }
  }
  if (w <= 0 || h <= 0) fail(path, "image has no pixels");
  if (w > kMaxTextureSide || h > kMaxTextureSide) {
    fail(path, "image is " + std::to_string(w) + " x " + std::to_string(h) + ", larger than the limit of " +
                   std::to_string(kMaxTextureSide) + " per side");
  }
  if (static_cast<std::size_t>(w) * static_cast<std::size_t>(h) > max_texels) {
    fail(path, "image is " + std::to_string(w) + " x " + std::to_string(h) +
                   ", more than the texture memory left for this model (" + std::to_string(max_texels) + " texels)");
  }

  std::unique_ptr<stbi_uc, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &channels, 4), stbi_image_free);
  if (!data) fail(path, "cannot decode image (" + stb_reason() + ")");

  Texture tex;
  tex.width = w;
  tex.height = h;
  tex.source = path;
  const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  tex.texels.resize(count);
  const stbi_uc* p = data.get();
  for (std::size_t i = 0; i < count; ++i, p += 4) tex.texels[i] = pack_rgba(p[0], p[1], p[2], p[3]);
  return tex;
}

Texture make_checker_texture() {
  constexpr int kSide = 256, kSquare = 32;
  Texture tex;
  tex.width = kSide;
  tex.height = kSide;
  tex.source = "checker";
  tex.texels.resize(static_cast<std::size_t>(kSide) * kSide);
  const uint32_t light = pack_rgba(255, 255, 255), dark = pack_rgba(64, 64, 64);
  for (int ty = 0; ty < kSide; ++ty) {
    for (int tx = 0; tx < kSide; ++tx) {
      tex.texels[static_cast<std::size_t>(ty) * kSide + tx] = ((tx / kSquare + ty / kSquare) % 2 == 0) ? light : dark;
    }
  }
  return tex;
}

}  // namespace tr
