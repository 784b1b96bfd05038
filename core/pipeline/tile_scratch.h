#pragma once
// One thread's TileWork::scratch (raster.h): allocated and zeroed on first use, then reused for
// every tile that thread rasterizes. (Not in raster.h, which SIMD translation units include: code
// here must not be compiled with their flags.)
#include <cstdint>
#include <vector>

#include "pipeline/raster.h"

namespace tr {

class TileScratch {
 public:
  float* get() {
    if (storage_.empty()) storage_.assign(kTileScratchFloats + kAlign / sizeof(float), 0.0f);
    const auto at = reinterpret_cast<std::uintptr_t>(storage_.data());
    return reinterpret_cast<float*>((at + kAlign - 1) & ~std::uintptr_t{kAlign - 1});
  }

 private:
  static constexpr std::size_t kAlign = 64;  // a cache line, and an AVX-512 register
  std::vector<float> storage_;
};

}  // namespace tr
