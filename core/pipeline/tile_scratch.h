#pragma once
// One thread's TileWork::scratch (raster.h): allocated and zeroed on first use, then reused for
// every tile that thread rasterizes. (Not in raster.h, which SIMD translation units include: code
// here must not be compiled with their flags.)
#include <cstddef>
#include <cstdint>
#include <vector>

#include "raster.h"

namespace tr {

class TileScratch {
 public:
  // Bytes, not floats: the kernel keeps words, floats and pointers there.
  std::byte* get() {
    if (storage_.empty()) storage_.assign(kTileScratchBytes + kAlign, std::byte{0});
    const auto at = reinterpret_cast<std::uintptr_t>(storage_.data());
    return storage_.data() + (((at + kAlign - 1) & ~std::uintptr_t{kAlign - 1}) - at);
  }

 private:
  static constexpr std::size_t kAlign = 64;  // a cache line, and an AVX-512 register
  std::vector<std::byte> storage_;
};

}  // namespace tr
