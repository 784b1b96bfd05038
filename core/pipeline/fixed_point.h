#pragma once
// Sub-pixel fixed point for coverage. Every coverage decision (facing, bounding box, spans, tile
// classification) is made on these snapped integers only; floats never decide coverage.
#include <cstdint>

namespace tr {

// 8 fractional bits (1/256 pixel), as D3D11, llvmpipe and dEQP's reference use.
inline constexpr int kSubpixelBits = 8;
inline constexpr int32_t kSubpixelOne = 1 << kSubpixelBits;
inline constexpr int32_t kSubpixelHalf = kSubpixelOne / 2;

// Clipping keeps every snapped vertex within this many pixels outside the frame (the guard band).
// With frames up to 8192 px, |coordinate| < 8192 + 16384 < 2^15 px, i.e. < 2^23 in fixed point, so
// edge products (dx * dy) stay below 2^48 and the span numerators below 2^50: exact in int64.
inline constexpr float kGuardBandPixels = 16384.0f;

// Fixed-point position of the centre of pixel column (or row) p.
static constexpr int64_t pixel_centre_fixed(int64_t p) { return p * kSubpixelOne + kSubpixelHalf; }

// (Helpers are static: SIMD translation units include this header with their own -m flags, and
// internal linkage keeps the linker from merging such a copy into baseline code.)
// Floor division for a positive divisor (C++ '/' truncates towards zero).
static constexpr int64_t floor_div(int64_t n, int64_t d) {
  int64_t q = n / d;
  return (n % d != 0 && n < 0) ? q - 1 : q;
}

// The first pixel p whose centre lies at or beyond the fixed-point coordinate v:
// min p with p * 256 + 128 >= v, i.e. ceil((v - 128) / 256). Spans and row ranges are
// [first_centre_at_or_after(start), first_centre_at_or_after(end)): a centre exactly on a top or left boundary is
// in, one on a bottom or right boundary is out (the top-left rule).
// ceil((v - half) / one) = floor((v - half + one - 1) / one); >> of a negative value is a floor
// (defined since C++20), so this is one add and one shift.
static constexpr int32_t first_centre_at_or_after(int64_t v) {
  return static_cast<int32_t>((v + (kSubpixelOne - kSubpixelHalf - 1)) >> kSubpixelBits);
}
static_assert(first_centre_at_or_after(128) == 0 && first_centre_at_or_after(129) == 1 && first_centre_at_or_after(127) == 0 &&
              first_centre_at_or_after(-128) == -1 && first_centre_at_or_after(-129) == -1 && first_centre_at_or_after(-127) == 0);

}  // namespace tr
