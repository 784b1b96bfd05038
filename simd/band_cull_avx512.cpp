// The cull pass of a banded frame sixteen triangles at a time (band_cull.h), built for avx512 (this
// file alone gets that ISA's flags; see cmake/IsaFlags.cmake). One lane a triangle: the early tests
// of cull_for_bands (primitive_stage.cpp) on all sixteen as lane masks, then each band's entries
// compressed out of the lanes in triangle order. One triangle at a time the pass takes about 50
// instructions a triangle and 57 more for each one it lists (callgrind, bunny-1080p), with a
// branch on every outcome.
#include <immintrin.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "kernels.h"
#include "pipeline/clip.h"
#include "pipeline/primitive_stage.h"

#ifndef __AVX512F__
#error "band_cull_avx512.cpp needs -mavx512f"
#endif

namespace tr::avx512 {
namespace {

// 64-bit lane masks of the even and of the odd 32-bit lanes, as one mask of the 32-bit lanes.
static inline __mmask16 interleave(__mmask8 even, __mmask8 odd) {
  return static_cast<__mmask16>(_pdep_u32(even, 0x5555u) | _pdep_u32(odd, 0xaaaau));
}

}  // namespace

bool band_cull16(const BandCullInput& in, std::size_t tri, uint32_t* const* lists, unsigned* count,
                 EarlyCounts& counts) {
  // The vertices' outcodes and snapped positions (x and y, a vertex's first 8 bytes): lane j of
  // vertex k is triangle tri + j's, put in its slot by scalar loads. (By gathers, three of 16
  // outcodes and six of 8 positions, Stage/cull_bands/bunny/avx512 took 348 us instead of 261: a
  // gather of 16 values takes about 27 cycles on this Zen 5, 5.4 ns.) Positions are used for the
  // triangles that get past the outcode tests only: the others' may be anything.
  const uint32_t* ip = in.indices + 3 * tri;
  alignas(64) uint32_t oc[3][16];
  alignas(64) uint64_t xy[3][16];
  for (int j = 0; j < 16; ++j) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t vertex = std::min(ip[3 * j + k], in.vertices);
      oc[k][j] = in.outcodes[vertex];
      std::memcpy(&xy[k][j], &in.screen[vertex], sizeof(uint64_t));
    }
  }
  const __m512i o0 = _mm512_load_si512(oc[0]), o1 = _mm512_load_si512(oc[1]), o2 = _mm512_load_si512(oc[2]);

  // EarlyTests::test: invalid, all outside one view plane, to be clipped.
  const __m512i any = _mm512_or_si512(_mm512_or_si512(o0, o1), o2), all = _mm512_and_si512(_mm512_and_si512(o0, o1), o2);
  const __mmask16 invalid = _mm512_test_epi32_mask(any, _mm512_set1_epi32(static_cast<int32_t>(kVertexInvalid)));
  const __mmask16 outside = _mm512_mask_test_epi32_mask(static_cast<__mmask16>(~invalid), all, _mm512_set1_epi32(kOutView));
  const __mmask16 clip = _mm512_mask_test_epi32_mask(static_cast<__mmask16>(~(invalid | outside)), any, _mm512_set1_epi32(kOutClip));
  const __mmask16 rest = static_cast<__mmask16>(~(invalid | outside | clip));

  __m512i x[3], y[3];
  const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
  const __m512i odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
  for (int k = 0; k < 3; ++k) {
    const __m512i lo = _mm512_load_si512(&xy[k][0]), hi = _mm512_load_si512(&xy[k][8]);
    x[k] = _mm512_permutex2var_epi32(lo, even, hi);
    y[k] = _mm512_permutex2var_epi32(lo, odd, hi);
  }
  // Twice the signed area, (x1 - x0)(y2 - y0) - (x2 - x0)(y1 - y0), in 64 bits as EarlyTests::area2
  // (the differences fit 32 bits: snapped positions lie within 2^23 of the origin): the even
  // lanes' products, then the odd lanes' moved down.
  const __m512i dx1 = _mm512_sub_epi32(x[1], x[0]), dy2 = _mm512_sub_epi32(y[2], y[0]);
  const __m512i dx2 = _mm512_sub_epi32(x[2], x[0]), dy1 = _mm512_sub_epi32(y[1], y[0]);
  auto area2 = [&](int shift) {
    auto part = [shift](__m512i p) { return shift ? _mm512_srli_epi64(p, 32) : p; };
    return _mm512_sub_epi64(_mm512_mul_epi32(part(dx1), part(dy2)), _mm512_mul_epi32(part(dx2), part(dy1)));
  };
  const __m512i area_even = area2(0), area_odd = area2(32), zero = _mm512_setzero_si512();
  const __mmask16 degenerate = rest & interleave(_mm512_cmpeq_epi64_mask(area_even, zero), _mm512_cmpeq_epi64_mask(area_odd, zero));
  const __mmask16 positive = interleave(_mm512_cmpgt_epi64_mask(area_even, zero), _mm512_cmpgt_epi64_mask(area_odd, zero));
  const __mmask16 negative = interleave(_mm512_cmplt_epi64_mask(area_even, zero), _mm512_cmplt_epi64_mask(area_odd, zero));
  const __mmask16 faced = static_cast<__mmask16>(rest & ~degenerate);
  const __mmask16 backface = faced & static_cast<__mmask16>((in.cull_back ? positive : 0) | (in.cull_front ? negative : 0));
  const __mmask16 setup = static_cast<__mmask16>(faced & ~backface);

  const __m512i index = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int32_t>(tri)),
                                         _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
  const __m512i clip_index = _mm512_mask_or_epi32(index, clip, index, _mm512_set1_epi32(static_cast<int32_t>(kListedClip)));
  const __m512i counted_flag = _mm512_set1_epi32(static_cast<int32_t>(kListedCounted));
  auto add_counts = [&] {
    counts.invalid += static_cast<unsigned>(__builtin_popcount(invalid));
    counts.outside += static_cast<unsigned>(__builtin_popcount(outside));
    counts.degenerate += static_cast<unsigned>(__builtin_popcount(degenerate));
    counts.backface += static_cast<unsigned>(__builtin_popcount(backface));
  };
  // (Lists compressed in a register and stored whole, each having room for 16: with a compressing
  // store to memory, Stage/cull_bands/bunny/avx512 took 213 us instead of 202.)
  if (in.bands == 1) {  // every triangle to set up or to clip is the one band's, and it counts them
    const __mmask16 listed = static_cast<__mmask16>(setup | clip);
    _mm512_storeu_si512(lists[0], _mm512_maskz_compress_epi32(listed, _mm512_or_si512(clip_index, counted_flag)));
    count[0] = static_cast<unsigned>(__builtin_popcount(listed));
    add_counts();
    return true;
  }

  // The tile rows of the pixel rows [row0, row1) setup will give a triangle: tr0 and tr1, as
  // cull_for_bands finds them (first_centre_at_or_after: (y + 127) >> 8).
  const __m512i round = _mm512_set1_epi32(kSubpixelOne - kSubpixelHalf - 1);
  const __m512i min_y = _mm512_min_epi32(_mm512_min_epi32(y[0], y[1]), y[2]), max_y = _mm512_max_epi32(_mm512_max_epi32(y[0], y[1]), y[2]);
  const __m512i row0 = _mm512_max_epi32(_mm512_srai_epi32(_mm512_add_epi32(min_y, round), kSubpixelBits), zero);
  const __m512i row1 = _mm512_min_epi32(_mm512_srai_epi32(_mm512_add_epi32(max_y, round), kSubpixelBits), _mm512_set1_epi32(in.height));
  const __m128i shift = _mm_cvtsi32_si128(in.shift);
  const __m512i tr0 = _mm512_sra_epi32(_mm512_min_epi32(row0, _mm512_set1_epi32(in.height - 1)), shift);
  const __m512i tr1 = _mm512_mask_mov_epi32(tr0, _mm512_cmplt_epi32_mask(row0, row1),
                                            _mm512_sra_epi32(_mm512_sub_epi32(row1, _mm512_set1_epi32(1)), shift));
  // Triangles over more than two tile rows reach bands in any pattern: the scalar pass lists them.
  if (_mm512_mask_cmpgt_epi32_mask(setup, tr1, _mm512_add_epi32(tr0, _mm512_set1_epi32(1))) != 0) return false;
  const __mmask16 two_rows = _mm512_mask_cmpneq_epi32_mask(setup, tr1, tr0);
  // Their bands: up to 32 tile rows (1080p in tiles of 64 pixels, 17 rows; in tiles of 32 it is 34)
  // from the table in two registers, more by gathers.
  __m512i band0, band1;
  if (in.rows <= 32) {
    const __m512i low = _mm512_loadu_si512(in.band_of_row), high = _mm512_loadu_si512(in.band_of_row + 16);
    band0 = _mm512_permutex2var_epi32(low, tr0, high);
    band1 = _mm512_permutex2var_epi32(low, tr1, high);
  } else {
    band0 = _mm512_mask_i32gather_epi32(zero, setup, tr0, in.band_of_row, 4);
    band1 = _mm512_mask_i32gather_epi32(zero, two_rows, tr1, in.band_of_row, 4);
  }

  // Each band's entries: every triangle to clip (band 0 counts it), and every one to set up that
  // has a row in the band (counted by the band of its first row).
  for (int band = 0; band < in.bands; ++band) {
    const __m512i which = _mm512_set1_epi32(band);
    const __mmask16 first = _mm512_mask_cmpeq_epi32_mask(setup, band0, which);
    const __mmask16 second = _mm512_mask_cmpeq_epi32_mask(two_rows, band1, which);
    const __mmask16 counted = band == 0 ? static_cast<__mmask16>(first | clip) : first;
    const __mmask16 listed = static_cast<__mmask16>(first | second | clip);
    _mm512_storeu_si512(lists[band], _mm512_maskz_compress_epi32(listed, _mm512_mask_or_epi32(clip_index, counted, clip_index, counted_flag)));
    count[band] = static_cast<unsigned>(__builtin_popcount(listed));
  }
  add_counts();
  return true;
}

}  // namespace tr::avx512
