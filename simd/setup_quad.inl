// setup_triangle (core/pipeline/setup.cpp) four triangles at a time, one per lane, for the avx2
// and avx512 backends (see core/pipeline/setup_quad.h). Every integer and double operation below
// is one of setup_triangle's, applied per lane in the same order, so each lane's results have the
// same bits.
//
// Included by setup_avx2.cpp and setup_avx512.cpp inside namespace tr::<isa>: the same 128- and
// 256-bit source, compiled a second time with the AVX-512 flags for that backend. There GCC has 32
// vector registers instead of 16 and the EVEX forms (mask registers, three-input logic): that build
// of this function addresses the stack 249 times instead of 301, and on the Zen 5 VM (interleaved,
// avx512 frames) sphere-1m went 16.87 -> 16.49 ms on one thread and 9.96 -> 9.65 on two,
// bunny-1080p 2.58 -> 2.54, spot-console 0.141 -> 0.139.
namespace {

// before(a, b) of setup_triangle, per lane: a.y < b.y || (a.y == b.y && a.x < b.x).
inline __m128i before(__m128i ax, __m128i ay, __m128i bx, __m128i by) {
  return _mm_or_si128(_mm_cmpgt_epi32(by, ay), _mm_and_si128(_mm_cmpeq_epi32(ay, by), _mm_cmpgt_epi32(bx, ax)));
}

// first_centre_at_or_after() per lane (the coordinates are far inside 32 bits, see setup.h).
inline __m128i first_centre(__m128i v) {
  return _mm_srai_epi32(_mm_add_epi32(v, _mm_set1_epi32(kSubpixelOne - kSubpixelHalf - 1)), kSubpixelBits);
}

inline __m128 blend(__m128 a, __m128 b, __m128i take_b) { return _mm_blendv_ps(a, b, _mm_castsi128_ps(take_b)); }

// setup_triangle's probe (kProbedCentres) for the lanes `probed` (boxes of that many centres or
// fewer) whose vertices lie within 2^14 fixed-point units (64 pixels) of each other in x and in y:
// make_edge_functions' integers relative to the vertices, in 32 bits (within that extent every
// product is below 2^28.1 and every sum below 2^29.1, as kernel.inl's small_edge_functions), for
// the centres (bx0 + k % w, by0 + k / w), k < centres. Sets the lanes that cover none in `empty`;
// the others of `probed` that are not that small stay in `late` (probed on their header, in 64
// bits, by covers_no_centre).
// (ext_x, ext_y: the vertices' extents, max - min, which the box was made from.)
void probe_small(__m128i x0, __m128i x1, __m128i x2, __m128i y0, __m128i y1, __m128i y2, __m128i ext_x, __m128i ext_y,
                 __m128i bx0, __m128i by0, __m128i w, __m128i centres, unsigned probed, unsigned& empty, unsigned& late) {
  const __m128i limit = _mm_set1_epi32(1 << 14);
  const unsigned small =
      probed & static_cast<unsigned>(_mm_movemask_ps(_mm_castsi128_ps(_mm_andnot_si128(_mm_or_si128(_mm_cmpgt_epi32(ext_x, limit),
                                                                                                     _mm_cmpgt_epi32(ext_y, limit)),
                                                                                        _mm_set1_epi32(-1)))));
  late = probed & ~small;
  if (!small) return;
  const __m128i zero = _mm_setzero_si128(), one = _mm_set1_epi32(1);
  // The sign that makes the interior positive (the area's, of the rotated vertices as the header's):
  // ns = -s, so a = -s * dy = sign(dy, ns) and b = s * dx = -sign(dx, ns).
  const __m128i area2 = _mm_sub_epi32(_mm_mullo_epi32(_mm_sub_epi32(x1, x0), _mm_sub_epi32(y2, y0)),
                                      _mm_mullo_epi32(_mm_sub_epi32(x2, x0), _mm_sub_epi32(y1, y0)));
  const __m128i ns = _mm_or_si128(_mm_cmpgt_epi32(area2, zero), one);
  const __m128i xs[3] = {x0, x1, x2}, ys[3] = {y0, y1, y2};
  __m128i a[3], b[3], bias[3];
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    const __m128i dx = _mm_sub_epi32(xs[j], xs[i]), dy = _mm_sub_epi32(ys[j], ys[i]);
    a[i] = _mm_sign_epi32(dy, ns);
    b[i] = _mm_sub_epi32(zero, _mm_sign_epi32(dx, ns));
    // A top-left edge (dy != 0 ? a > 0 : b > 0) keeps the centres on it; any other has bias 1.
    const __m128i top_left = _mm_blendv_epi8(_mm_cmpgt_epi32(a[i], zero), _mm_cmpgt_epi32(b[i], zero), _mm_cmpeq_epi32(dy, zero));
    bias[i] = _mm_andnot_si128(top_left, one);
  }
  // Edge i at the centres k = 0, 1, ... (column k % w, row k / w): exact at the first, then stepped
  // one centre to the right, or back to the row's first and one down where the row ends (the same
  // integers as evaluating each centre: 32-bit sums and products are exact modulo 2^32, and so are
  // their differences).
  const __m128i ox = _mm_add_epi32(_mm_slli_epi32(bx0, kSubpixelBits), _mm_set1_epi32(kSubpixelHalf));
  const __m128i oy = _mm_add_epi32(_mm_slli_epi32(by0, kSubpixelBits), _mm_set1_epi32(kSubpixelHalf));
  const __m128i w_less_one = _mm_sub_epi32(w, one);
  __m128i e[3], right[3], next_row[3];
  for (int i = 0; i < 3; ++i) {
    e[i] = _mm_sub_epi32(_mm_add_epi32(_mm_mullo_epi32(a[i], _mm_sub_epi32(ox, xs[i])), _mm_mullo_epi32(b[i], _mm_sub_epi32(oy, ys[i]))), bias[i]);
    right[i] = _mm_slli_epi32(a[i], kSubpixelBits);
    next_row[i] = _mm_sub_epi32(_mm_slli_epi32(b[i], kSubpixelBits), _mm_mullo_epi32(w_less_one, right[i]));
  }
  __m128i covered = zero, col = zero;
  for (int k = 0; k < kProbedCentres; ++k) {
    if (k > 0) {
      const __m128i next = _mm_add_epi32(col, one), wraps = _mm_cmpeq_epi32(next, w);
      col = _mm_andnot_si128(wraps, next);
      for (int i = 0; i < 3; ++i) e[i] = _mm_add_epi32(e[i], _mm_blendv_epi8(right[i], next_row[i], wraps));
    }
    // Inside where k < centres and no edge is negative.
    const __m128i outside = _mm_cmpgt_epi32(zero, _mm_or_si128(_mm_or_si128(e[0], e[1]), e[2]));
    covered = _mm_or_si128(covered, _mm_andnot_si128(outside, _mm_cmpgt_epi32(centres, _mm_set1_epi32(k))));
  }
  empty = small & ~static_cast<unsigned>(_mm_movemask_ps(_mm_castsi128_ps(covered)));
}

// The plane c, dx, dy of lane L (of four in each) at `out`.
template <int L>
inline void store_plane(__m128 c, __m128 dx, __m128 dy, float* out) {
  const __m128 c_dx = L < 2 ? _mm_unpacklo_ps(c, dx) : _mm_unpackhi_ps(c, dx);  // c, dx of lanes 0, 1 (2, 3)
  if constexpr (L % 2 == 0) _mm_storel_pi(reinterpret_cast<__m64*>(out), c_dx);
  else _mm_storeh_pi(reinterpret_cast<__m64*>(out), c_dx);
  _MM_EXTRACT_FLOAT(out[2], dy, L);
}

// The four floats at each lane's address (those `mask` selects; the others read as 0 and are not
// touched, so a lane may end its buffer), as four vectors of one value per lane.
inline void load_lanes(const float* l0, const float* l1, const float* l2, const float* l3, __m128i mask, __m128 out[4]) {
  __m128 r0 = _mm_maskload_ps(l0, mask), r1 = _mm_maskload_ps(l1, mask), r2 = _mm_maskload_ps(l2, mask), r3 = _mm_maskload_ps(l3, mask);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  out[0] = r0;
  out[1] = r1;
  out[2] = r2;
  out[3] = r3;
}

}  // namespace

unsigned setup_quad(const SetupQuadSource& src, const SetupQuad& q, std::byte* out, uint32_t bytes) {
  // The three vertices of the four lanes, as x, y, depth, inv_w per lane (a ProjectedVertex is
  // those four 32-bit values).
  static_assert(sizeof(ProjectedVertex) == 16, "a projected vertex is four 32-bit values");
  static_assert(offsetof(ScreenTriangle, bx0) == 24 && offsetof(ScreenTriangle, draw) == 32 &&
                    offsetof(ScreenTriangle, plane_count) == 34 && offsetof(ScreenTriangle, depth) == 36,
                "the header is written as three rows of four 32-bit values");
  __m128 f[3][4];  // [vertex][x, y, depth, inv_w]
  const __m128i all = _mm_set1_epi32(-1);
  auto screen = [&](int i, int l) { return reinterpret_cast<const float*>(src.screen + q.vertex[i][l]); };
  for (int i = 0; i < 3; ++i) load_lanes(screen(i, 0), screen(i, 1), screen(i, 2), screen(i, 3), all, f[i]);
  auto as_i = [](__m128 v) { return _mm_castps_si128(v); };
  auto as_f = [](__m128i v) { return _mm_castsi128_ps(v); };
  // Canonical rotation: m1 where vertex 1 comes before vertex 0, m2 where vertex 2 comes before the
  // earlier of those; the first vertex is then 2 (m2), else 1 (m1), else 0.
  const __m128i m1 = before(as_i(f[1][0]), as_i(f[1][1]), as_i(f[0][0]), as_i(f[0][1]));
  const __m128i sx = as_i(blend(f[0][0], f[1][0], m1)), sy = as_i(blend(f[0][1], f[1][1], m1));
  const __m128i m2 = before(as_i(f[2][0]), as_i(f[2][1]), sx, sy);
  // Rotated so that the first is vertex 0, the order kept: first 0 -> (0, 1, 2), 1 -> (1, 2, 0),
  // 2 -> (2, 0, 1), as setup.cpp's second and third.
  __m128 r[3][4];
  for (int c = 0; c < 4; ++c) {
    r[0][c] = blend(blend(f[0][c], f[1][c], m1), f[2][c], m2);
    r[1][c] = blend(blend(f[1][c], f[2][c], m1), f[0][c], m2);
    r[2][c] = blend(blend(f[2][c], f[0][c], m1), f[1][c], m2);
  }
  const __m128i x0 = as_i(r[0][0]), x1 = as_i(r[1][0]), x2 = as_i(r[2][0]);
  const __m128i y0 = as_i(r[0][1]), y1 = as_i(r[1][1]), y2 = as_i(r[2][1]);

  // The pixel box, clamped to the frame; lanes without a pixel centre in it are dropped.
  const __m128i zero = _mm_setzero_si128();
  const __m128i min_x = _mm_min_epi32(_mm_min_epi32(x0, x1), x2), max_x = _mm_max_epi32(_mm_max_epi32(x0, x1), x2);
  const __m128i max_y = _mm_max_epi32(y1, y2);  // (y0 is the least: the rotation)
  const __m128i bx0 = _mm_max_epi32(first_centre(min_x), zero);
  const __m128i bx1 = _mm_min_epi32(first_centre(max_x), _mm_set1_epi32(src.viewport.width));
  const __m128i by0 = _mm_max_epi32(first_centre(y0), zero);
  const __m128i by1 = _mm_min_epi32(first_centre(max_y), _mm_set1_epi32(src.viewport.height));
  const __m128i w = _mm_sub_epi32(bx1, bx0), h = _mm_sub_epi32(by1, by0);
  const unsigned nonempty = static_cast<unsigned>(_mm_movemask_ps(as_f(_mm_and_si128(_mm_cmpgt_epi32(w, zero), _mm_cmpgt_epi32(h, zero)))));
  if (nonempty == 0) return 0;
  const __m128i centres = _mm_mullo_epi32(w, h);
  const unsigned probed = nonempty & static_cast<unsigned>(_mm_movemask_ps(as_f(_mm_cmpgt_epi32(_mm_set1_epi32(kProbedCentres + 1), centres))));
  unsigned probe_empty = 0, probe_late = probed;  // dropped here; to be probed on the header written
  if (probed) {
    probe_small(x0, x1, x2, y0, y1, y2, _mm_sub_epi32(max_x, min_x), _mm_sub_epi32(max_y, y0), bx0, by0, w, centres, probed,
                probe_empty, probe_late);
  }

  // The plane solve in double, as setup_triangle. (x / 256 and x * (1 / 256) are both exact here,
  // the same double.)
  const __m256d inv_one = _mm256_set1_pd(1.0 / kSubpixelOne);
  const __m256d dx0 = _mm256_cvtepi32_pd(x0), dy0 = _mm256_cvtepi32_pd(y0);
  const __m256d px0 = _mm256_sub_pd(_mm256_mul_pd(dx0, inv_one), _mm256_cvtepi32_pd(bx0));
  const __m256d py0 = _mm256_sub_pd(_mm256_mul_pd(dy0, inv_one), _mm256_cvtepi32_pd(by0));
  const __m256d e1x = _mm256_mul_pd(_mm256_sub_pd(_mm256_cvtepi32_pd(x1), dx0), inv_one);
  const __m256d e1y = _mm256_mul_pd(_mm256_sub_pd(_mm256_cvtepi32_pd(y1), dy0), inv_one);
  const __m256d e2x = _mm256_mul_pd(_mm256_sub_pd(_mm256_cvtepi32_pd(x2), dx0), inv_one);
  const __m256d e2y = _mm256_mul_pd(_mm256_sub_pd(_mm256_cvtepi32_pd(y2), dy0), inv_one);
  const __m256d inv_det = _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sub_pd(_mm256_mul_pd(e1x, e2y), _mm256_mul_pd(e2x, e1y)));
  const __m256d sign = _mm256_set1_pd(-0.0);
  const __m256d kx1 = _mm256_mul_pd(e2y, inv_det), kx2 = _mm256_mul_pd(_mm256_xor_pd(e1y, sign), inv_det);
  const __m256d ky1 = _mm256_mul_pd(_mm256_xor_pd(e2x, sign), inv_det), ky2 = _mm256_mul_pd(e1x, inv_det);
  auto solve = [&](__m256d a0, __m256d a1, __m256d a2, __m128& c_out, __m128& dx_out, __m128& dy_out) {
    const __m256d da1 = _mm256_sub_pd(a1, a0), da2 = _mm256_sub_pd(a2, a0);
    const __m256d dx = _mm256_add_pd(_mm256_mul_pd(da1, kx1), _mm256_mul_pd(da2, kx2));
    const __m256d dy = _mm256_add_pd(_mm256_mul_pd(da1, ky1), _mm256_mul_pd(da2, ky2));
    const __m256d c = _mm256_sub_pd(_mm256_sub_pd(a0, _mm256_mul_pd(dx, px0)), _mm256_mul_pd(dy, py0));
    c_out = _mm256_cvtpd_ps(c);
    dx_out = _mm256_cvtpd_ps(dx);
    dy_out = _mm256_cvtpd_ps(dy);
  };
  __m128 depth_c, depth_dx, depth_dy;
  solve(_mm256_cvtps_pd(r[0][2]), _mm256_cvtps_pd(r[1][2]), _mm256_cvtps_pd(r[2][2]), depth_c, depth_dx, depth_dy);

  // The size flags, as triangle_size_flags: how far v1 and v2 reach from v0 (the topmost), and the
  // area in 32 bits, which is only read where they are near, and there is below 2^30.
  const __m128i reach = _mm_max_epi32(_mm_max_epi32(_mm_sub_epi32(max_x, x0), _mm_sub_epi32(x0, min_x)), _mm_sub_epi32(max_y, y0));
  const __m128i area2 = _mm_sub_epi32(_mm_mullo_epi32(_mm_sub_epi32(x1, x0), _mm_sub_epi32(y2, y0)),
                                      _mm_mullo_epi32(_mm_sub_epi32(x2, x0), _mm_sub_epi32(y1, y0)));
  const __m128i near = _mm_cmpgt_epi32(_mm_set1_epi32(kNearExtent + 1), reach);  // reach <= kNearExtent
  const __m128i near16 = _mm_cmpgt_epi32(_mm_set1_epi32(kNear16Extent + 1), reach);
  const __m128i near32 = _mm_cmpgt_epi32(_mm_set1_epi32(kNear32Extent + 1), reach);
  const __m128i abs_area2 = _mm_abs_epi32(area2);
  const __m128i area256 = _mm_cmpgt_epi32(_mm_set1_epi32(static_cast<int32_t>(kArea256Area2) + 1), abs_area2);
  const __m128i area512 = _mm_cmpgt_epi32(_mm_set1_epi32(static_cast<int32_t>(kArea512Area2) + 1), abs_area2);
  const __m128i positive = _mm_cmpgt_epi32(area2, zero);
  auto flag_if = [](__m128i m, int flag) { return _mm_and_si128(m, _mm_set1_epi32(flag)); };
  const __m128i size_flags =
      _mm_and_si128(near, _mm_or_si128(_mm_or_si128(_mm_set1_epi32(kTriNear), _mm_or_si128(flag_if(near16, kTriNear16), flag_if(near32, kTriNear32))),
                                       _mm_or_si128(_mm_or_si128(flag_if(area256, kTriArea256), flag_if(area512, kTriArea512)),
                                                    flag_if(positive, kTriPositiveArea))));

  // The headers as three rows of four 32-bit values per lane: x0 x1 x2 y0 | y1 y2 (bx0, by0)
  // (bx1, by1) | (draw, plane count, flags) and the depth plane.
  const __m128i low16 = _mm_set1_epi32(0xffff);
  __m128 h0 = as_f(x0), h1 = as_f(x1), h2 = as_f(x2), h3 = as_f(y0);
  _MM_TRANSPOSE4_PS(h0, h1, h2, h3);
  __m128 g0 = as_f(y1), g1 = as_f(y2), g2 = as_f(_mm_or_si128(_mm_and_si128(bx0, low16), _mm_slli_epi32(by0, 16)));
  __m128 g3 = as_f(_mm_or_si128(_mm_and_si128(bx1, low16), _mm_slli_epi32(by1, 16)));
  _MM_TRANSPOSE4_PS(g0, g1, g2, g3);
  const __m128i meta = _mm_or_si128(_mm_or_si128(_mm_load_si128(reinterpret_cast<const __m128i*>(q.draw)), _mm_set1_epi32(src.var_count << 16)),
                                     _mm_slli_epi32(size_flags, 24));
  __m128 d0 = as_f(meta), d1 = depth_c, d2 = depth_dx, d3 = depth_dy;
  _MM_TRANSPOSE4_PS(d0, d1, d2, d3);
  const __m128 rows[3][kQuadLanes] = {{h0, h1, h2, h3}, {g0, g1, g2, g3}, {d0, d1, d2, d3}};
  alignas(16) int32_t box_w[kQuadLanes], box_centres[kQuadLanes];
  _mm_store_si128(reinterpret_cast<__m128i*>(box_w), w);
  _mm_store_si128(reinterpret_cast<__m128i*>(box_centres), centres);

  // Each kept lane in turn at the next slot: its header, and the probe of a small box on the
  // header written; its planes go to planes_at[l] (a scratch row for the lanes dropped, so that the
  // planes below are stored without a test per lane).
  unsigned kept = 0;
  std::byte* slot = out;
  alignas(16) float scratch[3 * kMaxAttributePlanes + 4];
  float* planes_at[kQuadLanes] = {scratch, scratch, scratch, scratch};
  auto lane = [&](auto lane_index) {
    constexpr int l = decltype(lane_index)::value;
    if (!(nonempty >> l & 1u) || (probe_empty >> l & 1u)) return;
    float* t = reinterpret_cast<float*>(slot);
    _mm_storeu_ps(t, rows[0][l]);
    _mm_storeu_ps(t + 4, rows[1][l]);
    _mm_storeu_ps(t + 8, rows[2][l]);
    if ((probe_late >> l & 1u) && covers_no_centre(*reinterpret_cast<const ScreenTriangle*>(slot), box_w[l], box_centres[l])) return;
    planes_at[l] = t + 12;
    kept |= 1u << l;
    slot += bytes;
  };
  lane(std::integral_constant<int, 0>{});
  lane(std::integral_constant<int, 1>{});
  lane(std::integral_constant<int, 2>{});
  lane(std::integral_constant<int, 3>{});
  if (kept == 0) return 0;

  // Under perspective the planes carry a / w; w is 1 (exactly the value) otherwise.
  const __m256d one = _mm256_set1_pd(1.0);
  const __m256d wv[3] = {src.perspective ? _mm256_cvtps_pd(r[0][3]) : one, src.perspective ? _mm256_cvtps_pd(r[1][3]) : one,
                         src.perspective ? _mm256_cvtps_pd(r[2][3]) : one};
  // The varyings, four at a time: each lane's four values of a vertex in one load (masked past the
  // last, which may end the buffer), transposed to a vector per varying. (Gathering them instead,
  // a vector per varying and vertex, took sphere-1m's frame from 18.4 to 20.8 ms.)
  alignas(16) uint32_t at[3][kQuadLanes];  // where each lane's rotated vertex's varyings start
  {
    const __m128i vi0 = _mm_load_si128(reinterpret_cast<const __m128i*>(q.vertex[0]));
    const __m128i vi1 = _mm_load_si128(reinterpret_cast<const __m128i*>(q.vertex[1]));
    const __m128i vi2 = _mm_load_si128(reinterpret_cast<const __m128i*>(q.vertex[2]));
    auto pick = [&](__m128i a, __m128i b, __m128i c) { return _mm_blendv_epi8(_mm_blendv_epi8(a, b, m1), c, m2); };
    const __m128i stride = _mm_set1_epi32(src.var_count);
    _mm_store_si128(reinterpret_cast<__m128i*>(at[0]), _mm_mullo_epi32(pick(vi0, vi1, vi2), stride));
    _mm_store_si128(reinterpret_cast<__m128i*>(at[1]), _mm_mullo_epi32(pick(vi1, vi2, vi0), stride));
    _mm_store_si128(reinterpret_cast<__m128i*>(at[2]), _mm_mullo_epi32(pick(vi2, vi0, vi1), stride));
  }
  for (int k = 0; k < src.var_count; k += 4) {
    const int n = src.var_count - k < 4 ? src.var_count - k : 4;
    const __m128i mask = _mm_cmpgt_epi32(_mm_set1_epi32(n), _mm_setr_epi32(0, 1, 2, 3));
    __m256d a[3][4];  // [vertex][varying k + j], each times its w
    const float* base = src.varyings + k;
    for (int i = 0; i < 3; ++i) {
      __m128 v[4];
      load_lanes(base + at[i][0], base + at[i][1], base + at[i][2], base + at[i][3], mask, v);
      for (int j = 0; j < 4; ++j) a[i][j] = _mm256_mul_pd(_mm256_cvtps_pd(v[j]), wv[i]);
    }
    for (int j = 0; j < n; ++j) {
      __m128 c, dx, dy;
      solve(a[0][j], a[1][j], a[2][j], c, dx, dy);
      const int at_plane = 3 * (k + j);
      store_plane<0>(c, dx, dy, planes_at[0] + at_plane);
      store_plane<1>(c, dx, dy, planes_at[1] + at_plane);
      store_plane<2>(c, dx, dy, planes_at[2] + at_plane);
      store_plane<3>(c, dx, dy, planes_at[3] + at_plane);
    }
  }
  return kept;
}
