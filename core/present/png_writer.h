#pragma once
// PNG output of any RGBA8 image view (the `render` command, tests), through stb_image_write.
#include <cstdint>
#include <string>
#include <vector>

#include "../pipeline/framebuffer.h"

namespace tr {

// Writes the view as an 8-bit RGBA PNG to path ("-": standard output). A regular file is replaced
// only once the new one is written whole (through a file beside it, renamed over it), so a failed
// write leaves what was there. Throws std::runtime_error("<path>: cannot write PNG: <reason>") when
// the file cannot be opened or written whole, and std::invalid_argument for an empty or
// inconsistent view.
void write_png(const std::string& path, const ImageView& image);

// Whether write_png(path) writes to standard output: path is "-", or names the file stdout is open
// on (/dev/stdout, /proc/self/fd/1, a link to either, or the file stdout was redirected to), which
// is written through stdout itself.
bool writes_to_stdout(const std::string& path);

// Reads a PNG (or any stb_image format) as packed RGBA (pack_rgba), row 0 at the top, rows tightly
// packed. For tests and tools. Throws std::runtime_error("<path>: <reason>").
std::vector<uint32_t> read_png_rgba(const std::string& path, int& w, int& h);

}  // namespace tr
