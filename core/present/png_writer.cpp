#include "present/png_writer.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <new>
#include <stdexcept>

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

namespace tr {

void write_png(const std::string& path, const ImageView& image) {
  if (!image.pixels || image.width <= 0 || image.height <= 0 || image.stride < image.width) {
    throw std::invalid_argument(path + ": cannot write PNG of an empty or malformed image");
  }
  // Unpacked explicitly rather than reinterpreted, so the byte order is right on any host.
  const std::size_t w = static_cast<std::size_t>(image.width), h = static_cast<std::size_t>(image.height);
  std::vector<unsigned char> bytes(w * h * 4);
  unsigned char* out = bytes.data();
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x, out += 4) {
      const uint32_t c = image.at(x, y);
      out[0] = static_cast<unsigned char>(red_of(c));
      out[1] = static_cast<unsigned char>(green_of(c));
      out[2] = static_cast<unsigned char>(blue_of(c));
      out[3] = static_cast<unsigned char>(c >> 24);
    }
  }
  // Encoded in memory, then written here, because stbi_write_png ignores what fwrite and fclose
  // report: onto a full disk (or /dev/full) it wrote a truncated file and said it had succeeded.
  struct Encoded {
    std::vector<unsigned char> bytes;
    bool out_of_memory = false;
  } png;
  auto append = [](void* context, void* data, int size) {
    auto* to = static_cast<Encoded*>(context);
    try {  // (nothing may be thrown through stb's C frames)
      to->bytes.insert(to->bytes.end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
    } catch (const std::bad_alloc&) {
      to->out_of_memory = true;
    }
  };
  if (!stbi_write_png_to_func(append, &png, image.width, image.height, 4, bytes.data(), image.width * 4) ||
      png.out_of_memory) {
    throw std::runtime_error(path + ": cannot write PNG (encoding failed)");
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error(path + ": cannot write PNG: " + std::strerror(errno));
  bool ok = std::fwrite(png.bytes.data(), 1, png.bytes.size(), f) == png.bytes.size() && std::fflush(f) == 0;
  int reason = ok ? 0 : errno;
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    reason = errno;
  }
  if (!ok) {
    // No truncated PNG left behind; only a regular file is removed (never a device such as /dev/full).
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) std::filesystem::remove(path, ec);
    throw std::runtime_error(path + ": cannot write PNG: " + std::strerror(reason));
  }
}

std::vector<uint32_t> read_png_rgba(const std::string& path, int& w, int& h) {
  int channels = 0;
  std::unique_ptr<stbi_uc, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &channels, 4), stbi_image_free);
  if (!data) {
    const char* reason = stbi_failure_reason();
    throw std::runtime_error(path + ": " + (reason ? reason : "cannot read image"));
  }
  const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<uint32_t> pixels(count);
  const stbi_uc* p = data.get();
  for (std::size_t i = 0; i < count; ++i, p += 4) pixels[i] = pack_rgba(p[0], p[1], p[2], p[3]);
  return pixels;
}

}  // namespace tr
