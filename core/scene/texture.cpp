#include "scene/texture.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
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

// Binary PGM and PPM (P5, P6) are read here: Debian's stb_image (2.27) reads their 16-bit samples
// in the machine's byte order, not big-endian, then reduces them past its buffer (a segfault from
// 256 x 256 texels on); it reads a file cut short into uninitialised memory (another picture each
// run), and it does not scale by the maximum value.
bool is_binary_pnm(const std::string& path) {
  char magic[2] = {};
  std::ifstream in(path, std::ios::binary);
  return in.read(magic, 2) && magic[0] == 'P' && (magic[1] == '5' || magic[1] == '6');
}

// Netpbm's format: the magic, width, height and maximum value as decimal numbers separated by
// whitespace (and # comments to the end of a line), one whitespace byte, then the samples, rows
// top down, one byte each or two (big-endian) where the maximum value is over 255. A sample s is
// s * 255 / max, rounded to nearest. The size was checked against the limits already (stbi_info).
void read_pnm(const std::string& path, Texture& tex) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t at = 2;
  const auto number = [&]() -> long {
    for (;;) {
      while (at < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[at]))) ++at;
      if (at < bytes.size() && bytes[at] == '#') {
        while (at < bytes.size() && bytes[at] != '\n' && bytes[at] != '\r') ++at;
        continue;
      }
      break;
    }
    long v = 0;
    const std::size_t start = at;
    while (at < bytes.size() && std::isdigit(static_cast<unsigned char>(bytes[at])) && v <= 65536) v = v * 10 + (bytes[at++] - '0');
    return at == start ? -1 : v;
  };
  const long w = number(), h = number(), max = number();
  if (w != tex.width || h != tex.height || max < 1 || max > 65535 || at >= bytes.size() ||
      !std::isspace(static_cast<unsigned char>(bytes[at]))) {
    fail(path, "cannot decode image (a malformed PGM or PPM header)");
  }
  ++at;
  const int channels = bytes[1] == '5' ? 1 : 3, sample_bytes = max > 255 ? 2 : 1;
  const std::size_t count = tex.texels.size();
  const std::size_t need = count * static_cast<std::size_t>(channels * sample_bytes);
  if (bytes.size() - at < need) {
    fail(path, "cannot decode image (cut short: " + std::to_string(bytes.size() - at) + " bytes of samples where " +
                   std::to_string(w) + " x " + std::to_string(h) + " needs " + std::to_string(need) + ")");
  }
  const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + at;
  const auto sample = [&]() -> uint8_t {
    const uint32_t s = sample_bytes == 2 ? (uint32_t{p[0]} << 8) | p[1] : p[0];
    p += sample_bytes;
    return static_cast<uint8_t>((std::min<uint32_t>(s, uint32_t(max)) * 255 + uint32_t(max) / 2) / uint32_t(max));
  };
  for (std::size_t i = 0; i < count; ++i) {
    const uint8_t r = sample();
    const uint8_t g = channels == 3 ? sample() : r;
    const uint8_t b = channels == 3 ? sample() : r;
    tex.texels[i] = pack_rgba(r, g, b, 255);
  }
}

// An uncompressed TGA (types 1, 2, 3: colour-mapped, true-colour, grey) shorter than its header
// says: stb_image decodes it from memory it never wrote (another picture each run). Named .tga,
// as TGA has no signature (stb tries it last). Returns the reason, or "" when it is whole or no
// such file.
std::string short_tga_reason(const std::string& path) {
  if (path.size() < 4) return "";
  std::string ext = path.substr(path.size() - 4);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".tga") return "";
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamoff size = in.tellg();
  unsigned char b[18];
  in.seekg(0);
  if (size < 18 || !in.read(reinterpret_cast<char*>(b), sizeof b)) return "";
  const int type = b[2];
  if (type < 1 || type > 3) return "";
  const auto le16 = [&](int at) { return std::size_t{b[at]} | (std::size_t{b[at + 1]} << 8); };
  const std::size_t map = b[1] ? le16(5) * ((std::size_t{b[7]} + 7) / 8) : 0;
  const std::size_t need = 18 + std::size_t{b[0]} + map + le16(12) * le16(14) * ((std::size_t{b[16]} + 7) / 8);
  if (static_cast<std::size_t>(size) >= need) return "";
  return "cannot decode image (cut short: " + std::to_string(size) + " bytes where its header needs " + std::to_string(need) + ")";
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

  // Debian's stb_image (2.27 of 2022) loops forever on a truncated run-length Radiance file
  // (CVE-2021-42715); a texture here is 8 bits a channel anyway.
  if (stbi_is_hdr(path.c_str())) fail(path, "a Radiance HDR image, not supported as a texture");

  Texture tex;
  tex.width = w;
  tex.height = h;
  tex.source = path;
  const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  tex.texels.resize(count);
  if (const std::string why = short_tga_reason(path); !why.empty()) fail(path, why);
  if (is_binary_pnm(path)) {
    read_pnm(path, tex);
  } else {
    std::unique_ptr<stbi_uc, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &channels, 4), stbi_image_free);
    if (!data) fail(path, "cannot decode image (" + stb_reason() + ")");
    const stbi_uc* p = data.get();
    for (std::size_t i = 0; i < count; ++i, p += 4) tex.texels[i] = pack_rgba(p[0], p[1], p[2], p[3]);
  }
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
