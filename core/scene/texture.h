#pragma once
// An RGBA8 texture, row 0 at the top (as in the image file). Sampling uses v = 0 at the bottom row.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tr {

// A texture larger than this (per side) is refused with an error instead of exhausting memory.
inline constexpr int kMaxTextureSide = 16384;

struct Texture {
  int width = 0, height = 0;
  std::vector<uint32_t> texels;  // packed RGBA (pack_rgba), width * height, row 0 at the top
  std::string source;            // file it came from, for messages

  uint32_t texel(int x, int y) const { return texels[static_cast<std::size_t>(y) * width + x]; }
};

// Loads PNG/JPEG/TGA/BMP... through stb_image, converted to RGBA8.
// Throws std::runtime_error("<path>: <reason>") when the file is missing, not a regular file,
// unreadable, larger than kMaxTextureSide per side or than max_texels in all (both checked from
// the header, before decoding).
Texture load_texture(const std::string& path, std::size_t max_texels = std::size_t(kMaxTextureSide) * kMaxTextureSide);

// The canonical checker of SCENES.md: 256 x 256, 32 x 32 squares, white where (tx/32 + ty/32) is
// even, else RGB (64, 64, 64).
Texture make_checker_texture();

}  // namespace tr
