// The width-neutral raster kernel, included by raster_<isa>.cpp inside namespace tr::<isa> after
// that ISA's isa_<isa>.h (vf, vi, vm, kLanes and the vf_*/vi_*/m_* operations).
//
// Coverage is the scalar reference's exact pixel set: each row's span has the ends of its scanline
// walk (edge_walk.h), found for several rows at a time (row_spans), or small triangles' blocks test the
// exact edge functions. A span is then processed kLanes pixels at a time, in groups aligned to kLanes so that every
// colour/depth access is one aligned vector (rows are padded to 16 pixels, tiles start at
// multiples of 16, so a group never leaves its tile). The ragged ends of a span are lane masks.
// Every value is computed with the IEEE operations of raster_scalar.cpp / shade_scalar.h in the
// same order, so the bytes written are identical to the reference.
//
// Only intrinsics and static helpers are used here: an inline function shared with baseline code
// could be merged by the linker with the copy compiled for this ISA.

namespace {

constexpr float kInv255 = 1.0f / 255.0f;

// How many bin entries ahead the tile loop prefetches triangles (a few hundred cycles of work each).
constexpr uint32_t kPrefetchAhead = 16;

// Triangles whose other vertices lie within 64 pixels (2^14 fixed-point units, kNearExtent) of v0
// in x and below it in y (setup's kTriNear) take the block path, with 32-bit edge functions. Then
// |a| = |dy| <= 2^14 and |b| = |dx| <= 2^15, and every pixel centre evaluated (the bbox, its blocks
// moved back by fewer than a block's kW pixels in x and kH rows in y, walk_blocks_of) is within
// 2^15 + 2^12 + 2^8 of a vertex in x and 2^14 + 3 * 2^8 in y: each product stays below 2^29.3 and
// every edge value (and every partial sum formed on the way to it) below 2^30.2 in magnitude.
static_assert(kNearExtent == 64 * kSubpixelOne);

// Where a pixel costs almost nothing (unlit, untextured), visiting every block of the box (a right
// triangle leaves half of them empty) costs more than the span walk at smaller sizes than where
// pixels are shaded: there the block path ends at 16 pixels' reach (kTriNear16), or at 32
// (kTriNear32) with AVX-512, whose 16-lane spans leave more lanes empty. Unlit Fillrate sweep, one
// thread, pinned, medians of 5, against the earlier limit of 8 pixels: AVX2 px:50 6.21 -> 4.56 ms
// a frame, px:100 4.29 -> 3.67; AVX-512 px:50 5.95 -> 3.61, px:100 4.10 -> 2.49, px:250 2.63 ->
// 2.05, px:500 1.98 -> 1.65; 10 and 25 pixels unchanged (SSE4.1, also 16: px:50 -6%, px:100 +2%).
// 32 pixels for AVX2 made px:250 8% and px:500 22% slower (SSE4.1 17% and 28%). Shaded and
// textured triangles keep 64: their blocks fill lanes better than spans do, and an 8-pixel limit
// took spot-1080p (Phong, textured) from 1.39 to 1.91 ms on one thread. kBlockPathSize: the size
// flag a triangle of such a draw needs for the block path.
template <ShadingMode Mode, TexFilter Tex>
constexpr uint8_t kBlockPathSize = Mode != ShadingMode::Unlit || Tex != TexFilter::None ? kTriNear
                                   : kLanes >= 16                                        ? kTriNear32
                                                                                         : kTriNear16;

static inline int imin(int a, int b) { return a < b ? a : b; }
static inline int imax(int a, int b) { return a > b ? a : b; }

static inline vf clamp01(vf x) { return vf_min(vf_max(x, vf_set1(0.0f)), vf_set1(1.0f)); }

// cvtt(clamp01(base * k) * 255 + 0.5), as channel_byte().
static inline vi channel_byte(vf base, vf k) {
  return vi_cvtt(vf_add(vf_mul(clamp01(vf_mul(base, k)), vf_set1(255.0f)), vf_set1(0.5f)));
}

static inline vf channel_of(vi texel, int shift) {
  const vi c = shift == 0 ? vi_and(texel, vi_set1(0xff))
               : shift == 8 ? vi_and(vi_srl<8>(texel), vi_set1(0xff))
                            : vi_and(vi_srl<16>(texel), vi_set1(0xff));
  return vf_mul(vf_from_vi(c), vf_set1(kInv255));
}

// sample_nearest(): repeat wrap, v = 0 at the bottom row.
static inline vi sample_nearest(const DrawState& ds, vf u, vf v, vm active) {
  const vf uf = vf_sub(u, vf_floor(u)), vfr = vf_sub(v, vf_floor(v));
  const vi tx = vi_min(vi_max(vi_cvtt(vf_mul(uf, vf_set1(ds.tex_wf))), vi_set1(0)), vi_set1(ds.tex_w - 1));
  const vi ty = vi_min(vi_max(vi_cvtt(vf_mul(vfr, vf_set1(ds.tex_hf))), vi_set1(0)), vi_set1(ds.tex_h - 1));
  const vi row = vi_sub(vi_set1(ds.tex_h - 1), ty);
  return gather_i(ds.texels, vi_add(vi_mullo(row, vi_set1(ds.tex_w)), tx), active);
}

// ref::sample_bilinear(): four fetches, rows then columns, each lerp a + (b - a) * t.
static inline void sample_bilinear(const DrawState& ds, vf u, vf v, vm active, vf base[3]) {
  const vf su = vf_sub(vf_mul(vf_sub(u, vf_floor(u)), vf_set1(ds.tex_wf)), vf_set1(0.5f));
  const vf sv = vf_sub(vf_mul(vf_sub(v, vf_floor(v)), vf_set1(ds.tex_hf)), vf_set1(0.5f));
  const vf fu = vf_floor(su), fv = vf_floor(sv);
  const vf au = vf_sub(su, fu), av = vf_sub(sv, fv);
  auto wrap = [](vi i, int32_t n, vi& i0, vi& i1) {
    const vi last = vi_set1(n - 1);
    i0 = vi_min(blend_i(m_lt_i(i, vi_set1(0)), i, last), last);
    i1 = vi_add(i0, vi_set1(1));
    i1 = blend_i(m_lt_i(last, i1), i1, vi_set1(0));
  };
  vi x0, x1, y0, y1;
  wrap(vi_cvtt(fu), ds.tex_w, x0, x1);
  wrap(vi_cvtt(fv), ds.tex_h, y0, y1);
  const vi w = vi_set1(ds.tex_w), top_row = vi_set1(ds.tex_h - 1);
  const vi r0 = vi_mullo(vi_sub(top_row, y0), w), r1 = vi_mullo(vi_sub(top_row, y1), w);
  const vi t00 = gather_i(ds.texels, vi_add(r0, x0), active), t10 = gather_i(ds.texels, vi_add(r0, x1), active);
  const vi t01 = gather_i(ds.texels, vi_add(r1, x0), active), t11 = gather_i(ds.texels, vi_add(r1, x1), active);
  for (int c = 0; c < 3; ++c) {
    auto channel = [c](vi t) {
      const vi b = c == 0 ? vi_and(t, vi_set1(0xff)) : c == 1 ? vi_and(vi_srl<8>(t), vi_set1(0xff)) : vi_and(vi_srl<16>(t), vi_set1(0xff));
      return vf_from_vi(b);
    };
    const vf c00 = channel(t00), c10 = channel(t10), c01 = channel(t01), c11 = channel(t11);
    const vf top = vf_add(c00, vf_mul(vf_sub(c10, c00), au)), bottom = vf_add(c01, vf_mul(vf_sub(c11, c01), au));
    base[c] = vf_mul(vf_add(top, vf_mul(vf_sub(bottom, top), av)), vf_set1(kInv255));
  }
}

// max(0, (n . l) * inv_len) with l a broadcast unit vector, as ref::lambert().
static inline vf lambert(const vf n[3], vf lx, vf ly, vf lz, vf inv_len) {
  const vf d = vf_add(vf_add(vf_mul(n[0], lx), vf_mul(n[1], ly)), vf_mul(n[2], lz));
  return vf_max(vf_mul(d, inv_len), vf_set1(0.0f));
}

// ref::light_factor() on kLanes normals (and positions) at once.
template <bool PointLights>
static inline void light_factor(const DrawState& ds, const vf n[3], const vf p[3], vf k[3]) {
  const vf inv_len = vf_div(vf_set1(1.0f), vf_sqrt(vf_add(vf_add(vf_mul(n[0], n[0]), vf_mul(n[1], n[1])), vf_mul(n[2], n[2]))));
  for (int c = 0; c < 3; ++c) k[c] = vf_set1(ds.ambient[c]);
  for (int i = 0; i < ds.dir_count; ++i) {
    const vf lam = lambert(n, vf_set1(ds.dir[i][0]), vf_set1(ds.dir[i][1]), vf_set1(ds.dir[i][2]), inv_len);
    for (int c = 0; c < 3; ++c) k[c] = vf_add(k[c], vf_mul(vf_set1(ds.dir_scale[i][c]), lam));
  }
  if constexpr (PointLights) {
    for (int i = 0; i < ds.point_count; ++i) {
      vf l[3];
      for (int c = 0; c < 3; ++c) l[c] = vf_sub(vf_set1(ds.point_pos[i][c]), p[c]);
      const vf inv_l = vf_div(vf_set1(1.0f), vf_sqrt(vf_add(vf_add(vf_mul(l[0], l[0]), vf_mul(l[1], l[1])), vf_mul(l[2], l[2]))));
      for (int c = 0; c < 3; ++c) l[c] = vf_mul(l[c], inv_l);
      const vf lam = lambert(n, l[0], l[1], l[2], inv_len);
      for (int c = 0; c < 3; ++c) k[c] = vf_add(k[c], vf_mul(vf_set1(ds.point_scale[i][c]), lam));
    }
  }
}

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct Fragments {
  // What shading reads of a fragment besides its draw, in this order: u and v (textured), then the
  // lighting factor (Flat, Gouraud) or the normal and, with point lights, the world position
  // (Phong).
  static constexpr int kTex = Tex != TexFilter::None ? 2 : 0;
  static constexpr int kLit = Mode == ShadingMode::Flat || Mode == ShadingMode::Gouraud ? 3
                              : Mode == ShadingMode::Phong                               ? (PointLights ? 6 : 3)
                                                                                         : 0;
  static constexpr int kStored = kTex + kLit > 0 ? kTex + kLit : 1;
  static_assert(kStored <= kDeferredValues);

  // The values interpolated from a plane's row term: all but Flat's lighting factor (the constant
  // plane of its draw). Value s comes from plane plane_of(ds, s).
  static constexpr int kRowValues = Mode == ShadingMode::Flat ? kTex : kTex + kLit;
  static inline int plane_of(const DrawState& ds, int s) {
    if (s < kTex) return ds.uv_plane + s;
    if constexpr (Mode == ShadingMode::Gouraud) return ds.light_plane + (s - kTex);
    return s < kTex + 3 ? ds.normal_plane + (s - kTex) : ds.world_plane + (s - kTex - 3);
  }

  // The values of kLanes fragments. row(s, i) gives the row term (c + dy * fy) of value s, from
  // plane i, for each lane; recip is 1 / z (perspective) and unused otherwise.
  template <class Row>
  static inline void interpolate(const DrawState& ds, const Plane* pl, const Row& row, vf fx, vf recip, vf* out) {
    auto affine = [&](int s) {
      const int i = plane_of(ds, s);
      return vf_add(row(s, i), vf_mul(vf_set1(pl[i].dx), fx));
    };
    auto attr = [&](int s) { return Perspective ? vf_mul(affine(s), recip) : affine(s); };
    for (int s = 0; s < kTex; ++s) out[s] = attr(s);
    vf* k = out + kTex;
    if constexpr (Mode == ShadingMode::Flat) {
      const Plane& f = pl[ds.light_plane];
      k[0] = vf_set1(f.c);
      k[1] = vf_set1(f.dx);
      k[2] = vf_set1(f.dy);
    } else if constexpr (Mode == ShadingMode::Gouraud) {
      for (int c = 0; c < 3; ++c) k[c] = attr(kTex + c);
    } else if constexpr (Mode == ShadingMode::Phong) {
      for (int c = 0; c < 3; ++c) k[c] = affine(kTex + c);  // (n/w: its length cancels, see shade_scalar.h)
      if constexpr (PointLights) {
        for (int c = 0; c < 3; ++c) k[3 + c] = attr(kTex + 3 + c);
      }
    }
  }

  static inline vf recip_of(vf z) { return Perspective ? vf_div(vf_set1(1.0f), z) : vf_set1(1.0f); }

  // Colours of kLanes fragments from their interpolated values.
  static inline vi shade_values(const DrawState& ds, const vf* in, vm active) {
    const vi opaque = vi_set1(static_cast<int32_t>(0xff000000u));
    vf base[3];
    if constexpr (Tex == TexFilter::Nearest) {
      const vi texel = sample_nearest(ds, in[0], in[1], active);
      if constexpr (Mode == ShadingMode::Unlit) return vi_or(texel, opaque);
      base[0] = channel_of(texel, 0);
      base[1] = channel_of(texel, 8);
      base[2] = channel_of(texel, 16);
    } else if constexpr (Tex == TexFilter::Bilinear) {
      sample_bilinear(ds, in[0], in[1], active, base);
      if constexpr (Mode == ShadingMode::Unlit) {
        const vf one = vf_set1(1.0f);
        return vi_or(vi_or(channel_byte(base[0], one), vi_sll<8>(channel_byte(base[1], one))),
                     vi_or(vi_sll<16>(channel_byte(base[2], one)), opaque));
      }
    } else {
      if constexpr (Mode == ShadingMode::Unlit) return vi_set1(static_cast<int32_t>(ds.base_packed));
      for (int c = 0; c < 3; ++c) base[c] = vf_set1(ds.base[c]);
    }
    const vf* lit = in + kTex;
    vf k[3];
    if constexpr (Mode == ShadingMode::Phong) {
      light_factor<PointLights>(ds, lit, PointLights ? lit + 3 : lit, k);
    } else {
      for (int c = 0; c < 3; ++c) k[c] = lit[c];
    }
    const vi r = channel_byte(base[0], k[0]), g = channel_byte(base[1], k[1]), b = channel_byte(base[2], k[2]);
    return vi_or(vi_or(r, vi_sll<8>(g)), vi_or(vi_sll<16>(b), opaque));
  }
};

// Whether the tile is whole blocks wide and high (every tile but, in some frame sizes, those of the
// last column or row): there the blocks walk_blocks visits never leave it, see walk_blocks. (Tiles
// start at multiples of 16, so the tile's far edges decide.)
// (Whole blocks of either shape the walk may take.)
constexpr int kBlockAlignW = NarrowBlock::kW > WideBlock::kW ? NarrowBlock::kW : WideBlock::kW;
constexpr int kBlockAlignH = NarrowBlock::kH > WideBlock::kH ? NarrowBlock::kH : WideBlock::kH;
static inline bool tile_of_whole_blocks(const TileRect& rect) {
  return ((rect.x1 & (kBlockAlignW - 1)) | (rect.y1 & (kBlockAlignH - 1))) == 0;
}

// Whether triangle t takes the block path: setup found it `size` (kTriNear, kTriNear16 or
// kTriNear32), it does not cover the whole tile, and the tile is whole blocks.
static inline bool takes_blocks(const ScreenTriangle& t, const TileRect& rect, bool full_tile, uint8_t size) {
  return !full_tile && (t.flags & size) != 0 && tile_of_whole_blocks(rect);
}

// make_edge_functions() for a triangle that takes_blocks(), in 32-bit integers and relative to the
// centre of its box's first pixel (bx0, by0), edge i in lane i (lane 3 is unused): edge i at that
// centre (c0), and its steps per pixel in x and y. a * X + b * Y + c = a * (X - x_i) + b * (Y - y_i)
// - bias with c = -a * x_i - b * y_i - bias, so these are the same integers. Within kNearExtent
// every difference here is below 2^15 + 2^8 (the box's first centre lies within a pixel of the
// vertices' range) and every product below 2^29.1, and twice the area below 2^30.
// (One edge per lane: the three edges' setup and their values at each block are a few vector
// operations instead of a scalar sequence each, about 100 instructions a triangle fewer.)
struct SmallEdges {
  __m128i c0, step_x, step_y;
};
static inline __attribute__((always_inline)) SmallEdges small_edge_functions(const ScreenTriangle& t) {
  // Vertex i's x and y in lane i, from two loads of the header (x[3] and y[3] are its first 24
  // bytes): lane 3 holds y[0] and the box's first corner, and the edges' lane 3 is never read.
  const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.x));
  const __m128i y = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t.y));
  static_assert(offsetof(ScreenTriangle, y) == 12 && offsetof(ScreenTriangle, bx0) == 24);
  // Edge i runs from vertex i to vertex j = i + 1 (mod 3).
  const __m128i dx = _mm_sub_epi32(_mm_shuffle_epi32(x, _MM_SHUFFLE(3, 0, 2, 1)), x);
  const __m128i dy = _mm_sub_epi32(_mm_shuffle_epi32(y, _MM_SHUFFLE(3, 0, 2, 1)), y);
  // s makes the interior positive: a = -s * dy, b = s * dx, s the sign of the area (setup's).
  const int32_t s = (t.flags & kTriPositiveArea) != 0 ? 1 : -1;
  const __m128i a = _mm_sign_epi32(dy, _mm_set1_epi32(-s)), b = _mm_sign_epi32(dx, _mm_set1_epi32(s));
  // Top-left edges (dy != 0 ? a > 0 : b > 0) keep the centres on them; any other edge has bias 1.
  const __m128i zero = _mm_setzero_si128();
  const __m128i top_left = _mm_blendv_epi8(_mm_cmpgt_epi32(a, zero), _mm_cmpgt_epi32(b, zero), _mm_cmpeq_epi32(dy, zero));
  const __m128i ox = _mm_set1_epi32(t.bx0 * kSubpixelOne + kSubpixelHalf), oy = _mm_set1_epi32(t.by0 * kSubpixelOne + kSubpixelHalf);
  const __m128i c = _mm_add_epi32(_mm_mullo_epi32(a, _mm_sub_epi32(ox, x)), _mm_mullo_epi32(b, _mm_sub_epi32(oy, y)));
  return {_mm_add_epi32(c, _mm_xor_si128(top_left, _mm_set1_epi32(-1))),  // - (top_left ? 0 : 1)
          _mm_slli_epi32(a, kSubpixelBits), _mm_slli_epi32(b, kSubpixelBits)};
}

// Where the blocks of `size` pixels (a power of two) covering [lo, hi) start along one axis of a
// tile that ends at r1 and is whole blocks long: at lo, or moved back so that the last ends at r1.
// (They stay in the tile: [lo, hi) is in it, so the blocks' whole length is at most the tile's.)
template <int size>
static inline int block_start(int lo, int hi, int r1) {
  const int whole = (hi - lo + size - 1) & ~(size - 1);  // (hi > lo)
  return imin(lo, r1 - whole);
}

// Edge I's value at each lane's pixel of a block, less its value at the block's first pixel.
template <int I>
static inline vi lane_offsets(const SmallEdges& e, vi ldx, vi ldy) {
  return vi_add(vi_mullo(ldx, vi_splat_lane<I>(e.step_x)), vi_mullo(ldy, vi_splat_lane<I>(e.step_y)));
}

// The fragments of triangle t inside rect that pass the early depth test, a vector at a time:
// coverage, the depth test and the depth write (and the overdraw count). walk_blocks visits blocks
// (for the triangles that takes_blocks()), walk_spans the rows' spans. What becomes of the passing
// fragments is `out`'s:
//   out.block_row(by, fy)                 before the first fragments of a row of blocks (its first
//                                         pixel row by, fy per lane)
//   out.block<S>(bx, by, fx, z, pass)     an S::kW x S::kH block at pixel (bx, by)
//   out.span_row(y, fy)                   before the first fragments of a span (row y, fy of it)
//   out.span(gx, fx, z, pass)             kLanes pixels of that row from the aligned x = gx
// (A sink keeps what it needs of the row, its start in the buffers it writes: worked out per lane
// group, those addresses would be read back from the draw's structures after every store, which
// the compiler must assume may have changed them.)
// A sink whose block or span is a store or two (Out::kCheap) is also given the vectors where no
// fragment passes, so the walk has no branch on the depth test: with the depth of what is there
// unrelated to the triangle's, that branch is mispredicted often. Interleaved, one thread, 7
// rounds: unlit Fillrate/avx2 px:10 28.8 -> 23.6 ms, px:100 9.09 -> 7.29, px:500 4.41 -> 3.73
// (avx512 24.0 -> 21.6, 8.32 -> 7.28, 4.53 -> 3.78). Leaving values (a few interpolations and
// a store per value a block) keeps the branch: without it FillrateShaded px:100 was 8-30% slower.

// The part of t's pixel box inside rect, [x_lo, x_hi) x [y_begin, y_end); false when it is empty.
struct TileBox {
  int y_begin, y_end, x_lo, x_hi;
};
static inline bool box_in_tile(const ScreenTriangle& t, const TileRect& rect, TileBox& b) {
  b = {imax(t.by0, rect.y0), imin(t.by1, rect.y1), imax(t.bx0, rect.x0), imin(t.bx1, rect.x1)};
  return b.y_begin < b.y_end && b.x_lo < b.x_hi;
}

// walk_blocks with blocks of shape S (NarrowBlock or WideBlock of the ISA: kW x kH pixels, the lane
// layout, the block loads and stores).
template <class S, class Out>
static inline __attribute__((always_inline)) void walk_blocks_of(const ScreenTriangle& t, const RasterTarget& rt,
                                                                 const TileRect& rect, RasterCounters& counters,
                                                                 Out& out, const TileBox& box) {
  constexpr int kBlockW = S::kW, kBlockH = S::kH;
  // (Plain names, not a structured binding: the lambdas below capture them, which C++20 allows but
  // Debian 12's clang 14, the fuzz build's compiler, does not.)
  const int y_begin = box.y_begin, y_end = box.y_end, x_lo = box.x_lo, x_hi = box.x_hi;
  // What the walk reads of t, read once: through t every store below (depth, colour, the sink's
  // planes) may alias it as far as the compiler knows, and its box origin and depth plane were
  // read again for every block.
  const int bx0 = t.bx0, by0 = t.by0;
  const vf dz = vf_set1(t.depth.dx), depth_c = vf_set1(t.depth.c), depth_dy = vf_set1(t.depth.dy);
  uint64_t covered = 0, shaded = 0;
  // Small triangles: blocks of kBlockW x kBlockH pixels (4 x 4 or 8 x 2 with 16 lanes), so a
  // triangle of a few pixels fills lanes instead of leaving most of a 16-pixel row group empty. Coverage per
  // lane from the exact edge functions (top-left rule folded in) in 32-bit integers: relative to
  // the centre of pixel (bx0, by0) every term stays below 2^30.2, see kNearExtent. The same pixel
  // set as the scanline walk (tests compare them), without its divisions.
  const SmallEdges e = small_edge_functions(t);
  const vi ldx = S::lane_dx(), ldy = S::lane_dy();
  const vi lane_e0 = lane_offsets<0>(e, ldx, ldy), lane_e1 = lane_offsets<1>(e, ldx, ldy), lane_e2 = lane_offsets<2>(e, ldx, ldy);
  const std::ptrdiff_t stride = rt.stride;
  // The blocks start at the box's first pixel, moved back when the last would leave the tile
  // (another worker may be drawing the next one), so the fewest blocks the box's size allows cover
  // it: a box of 4 x 4 pixels is 2 blocks of 4 x 2 instead of 4.4 on average on the multiples of
  // the block size. The tile being whole blocks (takes_blocks), they never leave it, and so a lane
  // inside the three edges is inside the box as well: its pixel is in the tile, so in the frame,
  // and its centre is covered, so within the triangle's box (which holds every covered centre of
  // the frame). Hence no test of the lanes against the box (8 of the 27 instructions of a block
  // visit on AVX2, and 5 a row of blocks).
  const int first_by = block_start<kBlockH>(y_begin, y_end, rect.y1);
  // The edges at each block's first pixel, stepped from block to block (exact: integers, and every
  // block stepped to lies within the widened box of kNearExtent).
  const __m128i block_step_x = _mm_mullo_epi32(e.step_x, _mm_set1_epi32(kBlockW));
  const __m128i block_step_y = _mm_mullo_epi32(e.step_y, _mm_set1_epi32(kBlockH));
  auto edges_at = [&](int bx, int by) {
    return _mm_add_epi32(_mm_add_epi32(e.c0, _mm_mullo_epi32(e.step_x, _mm_set1_epi32(bx - bx0))),
                         _mm_mullo_epi32(e.step_y, _mm_set1_epi32(by - by0)));
  };
  // Inside all three edges: no sign bit in any of their values.
  auto inside_of = [&](__m128i edges) {
    return m_nonneg(vi_or(vi_or(vi_add(vi_splat_lane<0>(edges), lane_e0), vi_add(vi_splat_lane<1>(edges), lane_e1)),
                          vi_add(vi_splat_lane<2>(edges), lane_e2)));
  };
  // fx = float(x - bx0) + 0.5 and fy = float(y - by0) + 0.5 per lane, half-integers far below
  // 2^23: stepped by whole blocks they are exact, the same bits as formed afresh. So are the
  // products dz * fx of a column of blocks, formed once for the column: a block's depth
  // zrow + dz * fx is then one addition (each block formed its fx and the product again: 9
  // instructions of the 43 of a block drawn, unlit, AVX2).
  auto fx_at = [&](int bx) { return vf_add(vf_from_vi(vi_add(vi_set1(bx - bx0), ldx)), vf_set1(0.5f)); };
  const vf block_fy = vf_set1(static_cast<float>(kBlockH)), block_fx = vf_set1(static_cast<float>(kBlockW));
  // The row terms c + dy * fy of a row of blocks, per lane (lanes sit on different rows).
  vf zrow = vf_set1(0.0f);
  auto start_row = [&](int by, vf fy) __attribute__((always_inline)) {
    zrow = vf_add(depth_c, vf_mul(depth_dy, fy));
    out.block_row(by, fy);
  };
  // A block with lanes inside: the depth test and write, and the sink. dz_fx: dz * fx.
  auto draw_block = [&](int bx, int by, vf fx, vf dz_fx, vm inside) __attribute__((always_inline)) {
    covered += static_cast<uint64_t>(m_count(inside));
    const std::size_t at = static_cast<std::size_t>(by) * rt.stride + bx;
    if (rt.overdraw) S::store_i(rt.overdraw + at, stride, count_lanes(inside, S::load_i(rt.overdraw + at, stride)));
    const vf z = vf_add(zrow, dz_fx);
    const vf old_z = S::load_f(rt.depth + at, stride);
    const vm pass = m_and(inside, m_gt_f(z, old_z));
    if constexpr (!Out::kCheap) {
      if (!m_any(pass)) return;
    }
    S::store_f(rt.depth + at, stride, blend_f(pass, old_z, z));
    shaded += static_cast<uint64_t>(m_count(pass));
    out.template block<S>(bx, by, fx, z, pass);
  };
  // Boxes one or two blocks wide (nearly every triangle of the meshes and of the 10- and 100-pixel
  // sweeps): a row's blocks unrolled, starting at the box or moved back to end at the tile's edge
  // as below (two blocks only where the tile is at least that wide; the second may then lie
  // beyond the box, and its lanes outside an edge). The column loop's exit, which mispredicted
  // whenever the width in blocks changed from one triangle to the next (callgrind's branch model:
  // 0.98 times a draw call on the 10-pixel sweep, of 2.24 in all), is gone. (Drawing both blocks
  // of a row without testing each for lanes inside, for the sinks whose stores are cheap, was
  // slower: unlit Fillrate px:10 avx2 +4%, avx512 +8%.)
  auto walk_rows = [&](auto columns, int bx) __attribute__((always_inline)) {
    constexpr int kColumns = decltype(columns)::value;
    const vf fx_left = fx_at(bx), dz_left = vf_mul(dz, fx_left);
    vf fx_right = fx_left, dz_right = dz_left;
    if constexpr (kColumns == 2) {
      fx_right = vf_add(fx_left, block_fx);
      dz_right = vf_mul(dz, fx_right);
    }
    __m128i row_edges = edges_at(bx, first_by);
    vf fy = vf_add(vf_from_vi(vi_add(vi_set1(first_by - by0), ldy)), vf_set1(0.5f));
    for (int by = first_by; by < y_end;
         by += kBlockH, row_edges = _mm_add_epi32(row_edges, block_step_y), fy = vf_add(fy, block_fy)) {
      const vm left = inside_of(row_edges);
      if constexpr (kColumns == 1) {
        if (!m_any(left)) continue;
        start_row(by, fy);
        draw_block(bx, by, fx_left, dz_left, left);
      } else {
        const vm right = inside_of(_mm_add_epi32(row_edges, block_step_x));
        const bool any_left = m_any(left), any_right = m_any(right);
        if (!(any_left || any_right)) continue;
        start_row(by, fy);
        if (any_left) draw_block(bx, by, fx_left, dz_left, left);
        if (any_right) draw_block(bx + kBlockW, by, fx_right, dz_right, right);
      }
    }
  };
  const int width = x_hi - x_lo;
  if (width <= kBlockW) {
    walk_rows(std::integral_constant<int, 1>{}, imin(x_lo, rect.x1 - kBlockW));
  } else if (width <= 2 * kBlockW && rect.x1 - rect.x0 >= 2 * kBlockW) {
    walk_rows(std::integral_constant<int, 2>{}, imin(x_lo, rect.x1 - 2 * kBlockW));
  } else {
    const int first_bx = block_start<kBlockW>(x_lo, x_hi, rect.x1);
    const vf first_fx = fx_at(first_bx);
    __m128i row_edges = edges_at(first_bx, first_by);
    vf fy = vf_add(vf_from_vi(vi_add(vi_set1(first_by - by0), ldy)), vf_set1(0.5f));
    for (int by = first_by; by < y_end;
         by += kBlockH, row_edges = _mm_add_epi32(row_edges, block_step_y), fy = vf_add(fy, block_fy)) {
      bool row_ready = false;  // start_row at the row's first block with fragments
      __m128i edges = row_edges;
      vf fx = first_fx;
      for (int bx = first_bx; bx < x_hi;
           bx += kBlockW, edges = _mm_add_epi32(edges, block_step_x), fx = vf_add(fx, block_fx)) {
        const vm inside = inside_of(edges);
        if (!m_any(inside)) continue;
        if (!row_ready) {
          start_row(by, fy);
          row_ready = true;
        }
        draw_block(bx, by, fx, vf_mul(dz, fx), inside);
      }
    }
  }
  counters.pixels_covered += covered;
  counters.pixels_shaded += shaded;
}

// Where the ISA has two block shapes (AVX-512: 4 x 4 and 8 x 2), a box at least kWideFrom (5)
// pixels wide takes the wide one, any other the narrow one. A box 5 to 8 pixels wide is then one
// column of 8 x 2 blocks instead of two of 4 x 4, and a block's rows are two 32-byte loads and
// stores instead of four of 16: unlit Fillrate/avx512/px:10 12.8 -> 11.6 ms (one thread,
// interleaved, 5 rounds). With 8 x 2 blocks for every box, FillrateShaded px:10 was 5% slower and
// Stage/raster/sphere (mostly boxes of 2 or 3 pixels) 13%. A sink that leaves values (masked
// stores, five of them a row for a textured Phong draw) took the wide blocks from 9 x 5 pixels on
// while only triangles of up to 256 pixels left values; with 512 (kLeavesValuesArea), from 5
// pixels' width then: Stage/raster/bunny/avx512 1.170 -> 1.110 ms, bunny-1080p's frame 2.310 ->
// 2.264, spot-1080p's 0.788 -> 0.775, FillrateShaded/avx512/px:25 -3%, px:10 +3% (one thread,
// pinned, medians of 5).
constexpr int kWideFrom = 5;
template <class Out>
void walk_blocks(const ScreenTriangle& t, const RasterTarget& rt, const TileRect& rect, RasterCounters& counters,
                 Out& out) {
  TileBox box;
  if (!box_in_tile(t, rect, box)) return;
  if constexpr (std::is_same_v<NarrowBlock, WideBlock>) {
    walk_blocks_of<NarrowBlock>(t, rt, rect, counters, out, box);
  } else {
    if (box.x_hi - box.x_lo >= kWideFrom)
      walk_blocks_of<WideBlock>(t, rt, rect, counters, out, box);
    else
      walk_blocks_of<NarrowBlock>(t, rt, rect, counters, out, box);
  }
}

// walk_spans for a triangle that covers the whole tile, when the tile is whole lane groups wide (all
// of quads-64's layers), for a cheap sink: every lane of every row is inside, so the lanes' x and
// their comparison with the span's ends are left out. callgrind, Scene/quads-64/avx2's raster:
// 567M -> 469M instructions. Kept apart from walk_spans' loop, whose registers it cost otherwise:
// as a second loop in walk_spans, unlit Fillrate/avx2 px:100 +2.5%; with the lane group a helper
// shared by both, +1.4%. Aligned to a cache line: its loop is most of quads-64's time, and where
// other code moved it by 16 bytes (an unrelated change in walk_blocks), the same instructions
// took quads-64/avx2 from 12.7 to 15.2 ms a frame (one thread, interleaved, 5 rounds).
template <class Out>
__attribute__((noinline, aligned(64))) void walk_covered_tile(const ScreenTriangle& t, const RasterTarget& rt,
                                                              const TileRect& rect, RasterCounters& counters, Out& sink) {
  std::conditional_t<Out::kWalkCopies, Out, Out&> out = sink;  // see walk_spans
  const vf dz = vf_set1(t.depth.dx);
  vi shaded = vi_set1(0);
  const vf fx0 = vf_add(vf_add(vf_from_vi(vi_sub(vi_lanes(), vi_set1(t.bx0))), vf_set1(0.5f)), vf_set1(static_cast<float>(rect.x0)));
  float fy = static_cast<float>(rect.y0 - t.by0) + 0.5f;
  for (int y = rect.y0; y < rect.y1; ++y, fy += 1.0f) {
    const vf zrow = vf_set1(t.depth.c + t.depth.dy * fy);
    out.span_row(y, fy);
    float* depth = rt.depth + y * rt.stride;
    uint32_t* overdraw = rt.overdraw ? rt.overdraw + y * rt.stride : nullptr;
    vf fx = fx0;
    for (int gx = rect.x0; gx < rect.x1; gx += kLanes, fx = vf_add(fx, vf_set1(static_cast<float>(kLanes)))) {
      // walk_spans' lane group with every lane inside (and, the sink being cheap, no branch).
      if (overdraw) store_i(overdraw + gx, count_lanes(m_all(), load_i(overdraw + gx)));
      const vf z = vf_add(zrow, vf_mul(dz, fx)), old_z = load_f(depth + gx);
      const vm pass = m_gt_f(z, old_z);
      store_f(depth + gx, blend_f(pass, old_z, z));
      shaded = count_lanes(pass, shaded);
      out.span(gx, fx, z, pass);
    }
  }
  counters.pixels_covered += static_cast<uint64_t>(rect.x1 - rect.x0) * static_cast<uint64_t>(rect.y1 - rect.y0);
  counters.pixels_shaded += static_cast<uint64_t>(vi_sum(shaded));
}

// The spans of rows [y_begin, y_end) of t, clipped to [x_lo, x_hi), kDLanes rows at a time: the
// same integers as the scanline walk (edge_walk.h), whose two DDAs are serial from row to row and
// took 37 instructions a row, 30% of Fillrate/avx2/px:500's raster (callgrind, session 22).
//
// Why doubles give them exactly: a span end is ceil(N / D), N = (xa - 128) * dy + (256 * row + 128
// - ya) * dx and D = 256 * dy for the edge (xa, ya) -> (xb, yb) (edge_walk.h), with |N| < 2^50 and
// 0 < D < 2^32 (fixed_point.h: a dy across the guard band of a 1080p frame is 2^23.05, so D can pass
// 2^31), so N and D are exact doubles, and so is N0 + i * 256 * dx for the
// rows of a tile. On a row it bounds, the edge's intercept N / D lies between its end points, below
// 2^15 pixels in magnitude, which is what ceil_quotient needs. (Lanes of rows outside an edge's part
// of the triangle are computed and never used.)
// Each end is clamped to [x_lo, x_hi]: that keeps every span's emptiness (x_begin >= x_end) and
// every non-empty span's clipped ends, and the conversion to int32 in range.
constexpr int kMaxSpanRows = 128;  // the largest tile's rows
struct RowSpans {
  int32_t begin[kMaxSpanRows + kDLanes], end[kMaxSpanRows + kDLanes];
};

// N at `row`, its step from row to row, and D, of the edge a -> b (as doubles, all exact). A
// horizontal edge bounds no row (scanline_walk_start), and its D is made 1 only to keep the unused
// lanes' division finite.
struct EdgeTerms {
  double n, step, d;
};
static inline EdgeTerms edge_terms(int64_t xa, int64_t ya, int64_t xb, int64_t yb, int row) {
  const int64_t dy = yb - ya, dx = xb - xa;
  return {static_cast<double>((xa - kSubpixelHalf) * dy + (pixel_centre_fixed(row) - ya) * dx),
          static_cast<double>(dx * kSubpixelOne), dy != 0 ? static_cast<double>(dy * kSubpixelOne) : 1.0};
}

// ceil(n / d) for whole n and d within the bounds above: the rounded quotient is within 2^15 *
// 2^-53 = 2^-38 of n / d; a quotient that is not a whole number is at least 1 / d > 2^-32 from the
// whole numbers either side of it, and a whole one is rounded to itself, so the rounded quotient
// has the exact ceiling.
static inline vd ceil_quotient(vd n, vd d) { return vd_ceil(vd_div(n, d)); }

static inline __attribute__((always_inline)) void row_spans(const ScreenTriangle& t, const TileBox& box,
                                                            RowSpans& spans) {
  const TriangleSides sides = triangle_sides(t);  // as the scanline walk's
  const int64_t xt = t.x[0], yt = t.y[0], xm = t.x[sides.mid], ym = t.y[sides.mid], xb = t.x[sides.bot], yb = t.y[sides.bot];
  const EdgeTerms lng = edge_terms(xt, yt, xb, yb, box.y_begin);
  const EdgeTerms upper = edge_terms(xt, yt, xm, ym, box.y_begin);
  const EdgeTerms lower = edge_terms(xm, ym, xb, yb, box.y_begin);
  // Rows before mid_row take the upper short edge, the rest the lower one.
  const vd mid_i = vd_set1(static_cast<double>(sides.mid_row - box.y_begin));
  const vd lo = vd_set1(box.x_lo), hi = vd_set1(box.x_hi);
  int32_t* const long_out = sides.mid_left ? spans.end : spans.begin;
  int32_t* const short_out = sides.mid_left ? spans.begin : spans.end;
  const int rows = box.y_end - box.y_begin;
  vd i = vd_lanes();
  for (int r = 0; r < rows; r += kDLanes, i = vd_add(i, vd_set1(kDLanes))) {
    const vd xl = ceil_quotient(vd_add(vd_mul(i, vd_set1(lng.step)), vd_set1(lng.n)), vd_set1(lng.d));
    const vd ns = vd_select_lt(i, mid_i, vd_add(vd_mul(i, vd_set1(upper.step)), vd_set1(upper.n)),
                               vd_add(vd_mul(i, vd_set1(lower.step)), vd_set1(lower.n)));
    const vd xs = ceil_quotient(ns, vd_select_lt(i, mid_i, vd_set1(upper.d), vd_set1(lower.d)));
    store_vd_i32(long_out + r, vd_min(vd_max(xl, lo), hi));
    store_vd_i32(short_out + r, vd_min(vd_max(xs, lo), hi));
  }
}

template <class Out>
void walk_spans(const ScreenTriangle& t, const RasterTarget& rt, const TileRect& rect, bool full_tile,
                RasterCounters& counters, Out& sink) {
  // (Only where the walk is a function of its own: in the draws it is inlined into, ShadeNow's, the
  // test alone cost the draw registers, unlit Fillrate/avx2 px:10 +4.9%.)
  if constexpr (Out::kCheap && Out::kWalkCopies) {
    if (full_tile && ((rect.x0 | rect.x1) & (kLanes - 1)) == 0) return walk_covered_tile(t, rt, rect, counters, sink);
  }
  // A sink whose walk is compiled on its own (Out::kWalkCopies) is copied: through the reference
  // every store may alias its fields (the row's start, the number it writes), which were read again
  // for every lane group. Scene/quads-64/avx2's raster: 634M -> 567M instructions (callgrind). A
  // sink made in the function the walk is inlined into needs no copy (for ShadeNow's one-colour
  // spans the copy cost 0.5-1%).
  std::conditional_t<Out::kWalkCopies, Out, Out&> out = sink;
  TileBox box;
  if (!box_in_tile(t, rect, box)) return;
  const auto [y_begin, y_end, x_lo, x_hi] = box;
  const vi lanes = vi_lanes();
  const vf dz = vf_set1(t.depth.dx);
  uint64_t covered = 0;
  // The passing fragments counted per lane (at most the tile's pixels each) and summed at the end:
  // one vector operation a lane group instead of a mask move, a count and an add.
  vi shaded = vi_set1(0);
  RowSpans spans;
  if (!full_tile) row_spans(t, box, spans);
  // The target, read once (the sink's stores would make the compiler read it again every row).
  float* const depth_rows = rt.depth;
  uint32_t* const overdraw_rows = rt.overdraw;
  const std::ptrdiff_t stride = rt.stride;
  // fx = float(x - bx0) + 0.5 and fy = float(y - by0) + 0.5 are half-integers far below 2^23, so
  // stepping them (fx by whole lane groups from the lanes' values at x = 0, fy by rows) is exact
  // and gives the same bits as computing them afresh.
  const vf lane_fx = vf_add(vf_from_vi(vi_sub(lanes, vi_set1(t.bx0))), vf_set1(0.5f));
  float fy = static_cast<float>(y_begin - t.by0) + 0.5f;
  for (int y = y_begin; y < y_end; ++y, fy += 1.0f) {
    int xb = x_lo, xe = x_hi;
    if (!full_tile) {
      xb = spans.begin[y - y_begin];
      xe = spans.end[y - y_begin];
      if (xb >= xe) continue;
    }
    const vf zrow = vf_set1(t.depth.c + t.depth.dy * fy);
    out.span_row(y, fy);
    float* depth = depth_rows + y * stride;
    uint32_t* overdraw = overdraw_rows ? overdraw_rows + y * stride : nullptr;
    covered += static_cast<uint64_t>(xe - xb);
    const vi vxb = vi_set1(xb), vxe = vi_set1(xe);
    const int gx0 = xb & ~(kLanes - 1);
    vf fx = vf_add(lane_fx, vf_set1(static_cast<float>(gx0)));
    for (int gx = gx0; gx < xe; gx += kLanes, fx = vf_add(fx, vf_set1(static_cast<float>(kLanes)))) {
      const vi x = vi_add(vi_set1(gx), lanes);
      const vm inside = m_and(m_ge_i(x, vxb), m_lt_i(x, vxe));
      if (overdraw) store_i(overdraw + gx, count_lanes(inside, load_i(overdraw + gx)));
      const vf z = vf_add(zrow, vf_mul(dz, fx));
      const vf old_z = load_f(depth + gx);
      const vm pass = m_and(inside, m_gt_f(z, old_z));
      if constexpr (!Out::kCheap) {
        if (!m_any(pass)) continue;
      }
      store_f(depth + gx, blend_f(pass, old_z, z));
      shaded = count_lanes(pass, shaded);
      out.span(gx, fx, z, pass);
    }
  }
  counters.pixels_covered += covered;
  counters.pixels_shaded += static_cast<uint64_t>(vi_sum(shaded));
}

// The row terms (c + dy * fy) of a triangle's attribute planes, for the sinks that interpolate as
// the fragments pass.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct RowTerms {
  using F = Fragments<Mode, Tex, Perspective, PointLights>;
  const DrawState& ds;
  const Plane* pl;
  // Only the values shading reads, one per value slot (the planes of other draws' data and Flat's
  // constant plane are not evaluated). Not zeroed: a rep stos per small triangle measured 9% of
  // sphere's raster.
  vf rows[F::kRowValues > 0 ? F::kRowValues : 1];

  RowTerms(const DrawState& d, const ScreenTriangle& t) : ds(d), pl(reinterpret_cast<const Plane*>(&t + 1)) {}
  void block_row(int, vf fy) {  // lanes on different rows
    for (int s = 0; s < F::kRowValues; ++s) {
      const Plane& p = pl[F::plane_of(ds, s)];
      rows[s] = vf_add(vf_set1(p.c), vf_mul(vf_set1(p.dy), fy));
    }
  }
  void span_row(int, float fy) {
    for (int s = 0; s < F::kRowValues; ++s) {
      const Plane& p = pl[F::plane_of(ds, s)];
      rows[s] = vf_set1(p.c + p.dy * fy);
    }
  }
  void values(vf fx, vf z, vf* out) const {
    F::interpolate(ds, pl, [this](int s, int) { return rows[s]; }, fx, F::recip_of(z), out);
  }
};

// Shading as the fragments pass: the colour of every passing fragment is computed and written.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct ShadeNow : RowTerms<Mode, Tex, Perspective, PointLights> {
  using F = Fragments<Mode, Tex, Perspective, PointLights>;
  static constexpr bool kOneColour = Mode == ShadingMode::Unlit && Tex == TexFilter::None;
  static constexpr bool kCheap = kOneColour;
  static constexpr bool kWalkCopies = false;
  const RasterTarget& rt;
  uint32_t* color_row = nullptr;  // the current span's row, or the current block row's first
  vi one_colour;                  // kOneColour: every fragment's

  ShadeNow(const DrawState& d, const ScreenTriangle& t, const RasterTarget& r)
      : RowTerms<Mode, Tex, Perspective, PointLights>(d, t), rt(r), one_colour(vi_set1(static_cast<int32_t>(d.base_packed))) {}
  vi shade(vf fx, vf z, vm pass) const {
    if constexpr (kOneColour) {
      return one_colour;  // what shade_values gives, read from the draw once
    } else {
      vf v[F::kStored];
      this->values(fx, z, v);
      return F::shade_values(this->ds, v, pass);
    }
  }
  void block_row(int by, vf fy) {
    color_row = rt.color + static_cast<std::size_t>(by) * rt.stride;
    RowTerms<Mode, Tex, Perspective, PointLights>::block_row(by, fy);
  }
  template <class S>
  void block(int bx, int, vf fx, vf z, vm pass) {
    uint32_t* color = color_row + bx;
    const vi c = shade(fx, z, pass);
    const std::ptrdiff_t stride = rt.stride;
    S::store_i(color, stride, blend_i(pass, S::load_i(color, stride), c));
  }
  void span_row(int y, float fy) {
    color_row = rt.color + static_cast<std::size_t>(y) * rt.stride;
    RowTerms<Mode, Tex, Perspective, PointLights>::span_row(y, fy);
  }
  void span(int gx, vf fx, vf z, vm pass) {
    uint32_t* color = color_row + gx;
    const vi c = shade(fx, z, pass);
    store_i(color, blend_i(pass, load_i(color), c));
  }
};

// A deferred tile (TileWork::scratch, see raster.h), what its pixels' waiting fragments left: per
// pixel a word, 0 when no fragment waits, kValuesLeft when the fragment left its interpolated values
// in the value planes, and n >= kFirstNumber when it left only the number of its triangle,
// triangles[n - kFirstNumber].
struct DeferredTile {
  uint32_t* words;                   // kDeferredTile per row, from the tile's corner
  float* values;                     // value plane k at values + k * kDeferredPlane
  const ScreenTriangle** triangles;  // the numbered triangles since the last shading pass
  uint32_t count;
  // The tile's colour is still to be cleared (to clear_color): the next shading pass writes it
  // where no fragment waits, see raster_tile.
  bool clear_pending;
  uint32_t clear_color;
};
constexpr uint32_t kValuesLeft = 1, kFirstNumber = 2;
constexpr std::size_t kDeferredPlane = kDeferredPlaneFloats;  // floats from a value plane to the next

static inline std::size_t tile_offset(const TileRect& rect, int x, int y) {
  return static_cast<std::size_t>(y - rect.y0) * kDeferredTile + static_cast<std::size_t>(x - rect.x0);
}
// tile_offset(rect, x, y) - x: what the sinks keep of a row, to add the frame's x to.
static inline std::ptrdiff_t tile_row_offset(const TileRect& rect, int y) {
  return static_cast<std::ptrdiff_t>(tile_offset(rect, rect.x0, y)) - rect.x0;
}

// Deferring a small triangle (walk_blocks): its fragments leave their values, interpolated as
// they pass; looking its planes up again for each of the few pixels it has would cost more.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct LeaveValues : RowTerms<Mode, Tex, Perspective, PointLights> {
  using F = Fragments<Mode, Tex, Perspective, PointLights>;
  static constexpr bool kCheap = false;
  DeferredTile& d;
  const TileRect& rect;

  std::ptrdiff_t row = 0;  // tile_row_offset of the current block row's first row

  LeaveValues(const DrawState& s, const ScreenTriangle& t, DeferredTile& dt, const TileRect& r)
      : RowTerms<Mode, Tex, Perspective, PointLights>(s, t), d(dt), rect(r) {}
  void block_row(int by, vf fy) {
    row = tile_row_offset(rect, by);
    RowTerms<Mode, Tex, Perspective, PointLights>::block_row(by, fy);
  }
  template <class S>
  void block(int bx, int, vf fx, vf z, vm pass) {
    vf v[F::kStored];
    this->values(fx, z, v);
    // The planes' start, read once: every store below may alias d as far as the compiler knows.
    float* const values = d.values + (row + bx);
    uint32_t* const words = d.words + (row + bx);
    for (int k = 0; k < F::kStored; ++k) S::store_f_masked(values + k * kDeferredPlane, kDeferredTile, pass, v[k]);
    S::store_i(words, kDeferredTile, blend_i(pass, S::load_i(words, kDeferredTile), vi_set1(kValuesLeft)));
  }
};

// Deferring a large triangle (walk_spans): its fragments leave only its number, one word per pixel, and shading
// interpolates their values from its planes. Nothing of the draw is read here, so one walk serves
// every shading mode.
struct LeaveNumber {
  static constexpr bool kCheap = true;
  static constexpr bool kWalkCopies = true;  // walk_spans<LeaveNumber> is one function for every mode
  DeferredTile& d;
  const TileRect& rect;
  vi number;
  uint32_t* words = d.words;
  std::ptrdiff_t row = 0;  // tile_row_offset of the current span's row

  void span_row(int y, float) { row = tile_row_offset(rect, y); }
  void span(int gx, vf, vf, vm pass) {
    uint32_t* at = words + (row + gx);
    store_i(at, blend_i(pass, load_i(at), number));
  }
};

// Which deferred triangles leave their number (on spans) rather than their values (on blocks):
// those of more than 256 pixels (setup's kTriArea256; with AVX-512 512, kTriArea512), or beyond
// the block path's kNearExtent, or in a tile that is not whole blocks (at the frame's edge). A
// pixel of a triangle that leaves values costs a few masked stores; one that leaves its number
// costs, when shaded, a share of a look-up of the triangle's planes for each row group it has
// pixels in, which only large triangles make small. Interleaved runs against leaving values up to
// 32 pixels' extent (one thread): FillrateShaded/avx2/px:500 11.0 -> 8.4 ms, avx512 7.6 -> 6.2,
// spot-1080p and quads-64 unchanged; a limit of 128 pixels cost spot-1080p 5-8%. With AVX-512, 512
// pixels took spot-1080p's frame from 0.856 to 0.797 ms (one thread, pinned, medians of 3; 1024:
// 0.801, 2048: 0.811) and FillrateShaded/avx512/px:500 4.49 -> 4.28; with AVX2 they made spot 4%
// faster but px:500 22% slower (SSE4.1: spot unchanged, px:500 22% slower), so these keep 256.
constexpr uint8_t kLeavesValuesArea = kLanes >= 16 ? kTriArea512 : kTriArea256;
static inline bool leaves_number(const ScreenTriangle& t, const TileRect& rect, bool full_tile) {
  return !takes_blocks(t, rect, full_tile, kTriNear) || (t.flags & kLeavesValuesArea) == 0;
}

// shade_deferred's pass over the tile; Clearing: the tile's colour has not been written since its
// clear was put off, so pixels without a waiting fragment get the clear colour (a plain store
// where the clear and the blend would have stored twice and loaded once).
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights, bool Clearing>
void shade_waiting(const DrawState& draw, const RasterTarget& rt, const TileRect& tile, DeferredTile& d) {
  using F = Fragments<Mode, Tex, Perspective, PointLights>;
  // Copies: the colour and word stores would make the compiler read the tile's bounds and the
  // draw's integers (texture size, light counts) again for every vector.
  const TileRect rect = tile;
  const DrawState ds = draw;
  const vi none = vi_set1(0), left = vi_set1(kValuesLeft), lanes = vi_lanes();
  const vi clear = vi_set1(static_cast<int32_t>(d.clear_color));
  alignas(64) uint32_t lane_words[kLanes];
  for (int y = rect.y0; y < rect.y1; ++y) {
    uint32_t* color = rt.color + static_cast<std::size_t>(y) * rt.stride;
    const float* depth = rt.depth + static_cast<std::size_t>(y) * rt.stride;
    // (Tiles start at multiples of 16 and rows are padded to 16: whole groups stay in the row.)
    for (int x = rect.x0; x < rect.x1; x += kLanes) {
      const std::size_t at = tile_offset(rect, x, y);
      const vi word = load_i(d.words + at);
      const vm waiting = m_lt_i(none, word);
      if (!m_any(waiting)) {
        if constexpr (Clearing) store_i(color + x, clear);
        continue;
      }
      const vm stored = m_eq_i(word, left);
      const vm todo = m_andnot(stored, waiting);
      vf values[F::kStored] = {};  // (always written below; this only tells the compiler so)
      const bool have = m_any(stored);
      if (have) {
        for (int k = 0; k < F::kStored; ++k) values[k] = load_f(d.values + k * kDeferredPlane + at);
      }
      // A triangle's lanes in a row are one run, or a few where later fragments cut it: one pass
      // per run, each independent of the others (a loop over the lanes still to do would wait for
      // each pass to finish before it knew the next). Bit l of runs: lane l is to do and its number
      // differs from lane l - 1's (lane 0 is compared with 0), so a run starts there. (m_andnot(a,
      // b) is b and not a, as _mm_andnot's operand order.)
      unsigned runs = m_bits(m_andnot(m_eq_i(word, vi_lane_up(word)), todo));
      if (runs) {
        store_i(lane_words, word);
        const vf recip = Perspective ? F::recip_of(load_f(depth + x)) : vf_set1(1.0f);
        const vi px = vi_add(vi_set1(x), lanes);
        // The values of the lanes of the triangle whose run starts at lane l (into out, all lanes),
        // and which lanes are its.
        auto triangle_values = [&](int l, vf* out) {
          const uint32_t n = lane_words[l];
          const ScreenTriangle& t = *d.triangles[n - kFirstNumber];
          const Plane* pl = reinterpret_cast<const Plane*>(&t + 1);
          const float fy = static_cast<float>(y - t.by0) + 0.5f;
          const vf fx = vf_add(vf_from_vi(vi_sub(px, vi_set1(t.bx0))), vf_set1(0.5f));
          F::interpolate(ds, pl, [pl, fy](int, int i) { return vf_set1(pl[i].c + pl[i].dy * fy); }, fx, recip, out);
          return m_eq_i(word, vi_set1(static_cast<int32_t>(n)));
        };
        if (!have) {
          triangle_values(__builtin_ctz(runs), values);
          runs &= runs - 1;
        }
        for (; runs; runs &= runs - 1) {
          vf v[F::kStored];
          const vm mine = triangle_values(__builtin_ctz(runs), v);
          for (int k = 0; k < F::kStored; ++k) values[k] = blend_f(mine, values[k], v[k]);
        }
      }
      const vi c = F::shade_values(ds, values, waiting);
      store_i(color + x, blend_i(waiting, Clearing ? clear : load_i(color + x), c));
      store_i(d.words + at, none);
    }
  }
  d.count = 0;
}

// The second pass of a deferred tile: every pixel with a waiting fragment gets its colour, and its
// word is cleared. A pixel's final colour is that of the last fragment to pass its depth test, so
// shading only that one gives the same bytes as shading each fragment as it is drawn, with whole
// vectors of pixels instead of a few lanes per triangle. Values a fragment did not leave are
// interpolated here from its triangle's planes with the operations a draw uses (the row terms
// c + dy * fy are the same whether lanes share a row or not); its z is what it left in the depth
// buffer, so 1/z is one division per vector whatever triangles its lanes belong to.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
void shade_deferred(const DrawState& draw, const RasterTarget& rt, const TileRect& tile, DeferredTile& d) {
  if (d.clear_pending) {
    d.clear_pending = false;
    shade_waiting<Mode, Tex, Perspective, PointLights, true>(draw, rt, tile, d);
  } else {
    shade_waiting<Mode, Tex, Perspective, PointLights, false>(draw, rt, tile, d);
  }
}

// Which draws defer their shading where a tile can (raster_tile): the textured and the Phong-lit.
template <ShadingMode Mode, TexFilter Tex>
constexpr bool kDefers = Tex != TexFilter::None || Mode == ShadingMode::Phong;
static inline bool defers(const DrawState& ds) { return ds.filter() != TexFilter::None || ds.mode == ShadingMode::Phong; }

// (Inlined into draw_run, its one caller. Called once a triangle from the tile loop, through a
// pointer, with its entry and exit and the target and tile read again each time, the 10-pixel
// unlit sweep's raster took 28 instructions a triangle more: 408M against 384M, callgrind,
// Fillrate/avx2/px:10.)
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
static inline __attribute__((always_inline)) void draw_triangle(const ScreenTriangle& t, const DrawState& ds,
                                                                const RasterTarget& rt, const TileRect& rect,
                                                                bool full_tile, RasterCounters& counters,
                                                                DeferredTile* d) {
  if constexpr (kDefers<Mode, Tex>) {
    if (d) {
      if (leaves_number(t, rect, full_tile)) {
        if (d->count == kDeferredTriangles) shade_deferred<Mode, Tex, Perspective, PointLights>(ds, rt, rect, *d);
        d->triangles[d->count] = &t;
        LeaveNumber out{*d, rect, vi_set1(static_cast<int32_t>(d->count + kFirstNumber))};
        ++d->count;
        walk_spans(t, rt, rect, full_tile, counters, out);
      } else {
        LeaveValues<Mode, Tex, Perspective, PointLights> out(ds, t, *d, rect);
        walk_blocks(t, rt, rect, counters, out);
      }
      return;
    }
  }
  ShadeNow<Mode, Tex, Perspective, PointLights> out(ds, t, rt);
  if (takes_blocks(t, rect, full_tile, kBlockPathSize<Mode, Tex>)) walk_blocks(t, rt, rect, counters, out);
  else walk_spans(t, rt, rect, full_tile, counters, out);
}

// Draws bin's triangles from entry i on while they use the draw state ds; returns the entry where
// another state begins (or the bin's count). One call a run of triangles instead of one a
// triangle: the target, the tile and the counters stay in registers from triangle to triangle.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
uint32_t draw_run(const BinRange& bin, uint32_t i, const DrawState& ds, const TileWork& work,
                  RasterCounters& counters, DeferredTile* d) {
  // Copies, read once: every store of the draws may alias them as far as the compiler knows.
  const RasterTarget rt = work.target;
  const TileRect rect = work.rect;
  const DrawState* const draws = work.draws;
  const std::byte* const arena = bin.arena;
  const uint32_t* const refs = bin.refs;
  const uint32_t count = bin.count;
  RasterCounters local{};
  for (; i < count; ++i) {
    // A tile's triangles are wherever setup put them in the chunk's arena; when the triangles of
    // a tile are far apart in submission order each one is a cache miss, so fetch ahead: both
    // lines a header can straddle (48 bytes at any 16-byte granule), which took the Fillrate
    // sweep's 10-pixel triangles (random places, every one a miss) from 36.6 to 32.4 ms a frame
    // unlit and 66 to 58 ms shaded (AVX2, one thread, interleaved, medians of 5).
    if (i + kPrefetchAhead < count) {
      const std::byte* next = reinterpret_cast<const std::byte*>(binned_triangle(arena, refs[i + kPrefetchAhead]));
      __builtin_prefetch(next);
      __builtin_prefetch(next + 63);
    }
    const uint32_t ref = refs[i];
    const ScreenTriangle& t = *binned_triangle(arena, ref);
    if (&draws[t.draw] != &ds) break;
    draw_triangle<Mode, Tex, Perspective, PointLights>(t, ds, rt, rect, (ref & kBinFullTile) != 0, local, d);
  }
  counters.pixels_covered += local.pixels_covered;
  counters.pixels_shaded += local.pixels_shaded;
  return i;
}

using DrawFn = uint32_t (*)(const BinRange&, uint32_t, const DrawState&, const TileWork&, RasterCounters&, DeferredTile*);

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct DrawKernel {
  static constexpr DrawFn fn = draw_run<Mode, Tex, Perspective, PointLights>;
};

using ShadeFn = void (*)(const DrawState&, const RasterTarget&, const TileRect&, DeferredTile&);

// Draws that never defer have no second pass to compile.
template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
constexpr ShadeFn shade_fn() {
  if constexpr (!kDefers<Mode, Tex>) return nullptr;
  else return shade_deferred<Mode, Tex, Perspective, PointLights>;
}

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct ShadeKernel {
  static constexpr ShadeFn fn = shade_fn<Mode, Tex, Perspective, PointLights>();
};

// A tile that no triangle touches is only written by its clear, so the clear streams past the
// caches (no read for ownership; about half the memory traffic for the background of a frame).
// Colour and Depth: which buffers it clears (depth with the overdraw counts).
template <bool Streaming, bool Colour, bool Depth>
void clear_tile(const TileWork& w) {
  const vi color = vi_set1(static_cast<int32_t>(w.clear_color));
  const vf zero = vf_set1(0.0f);
  const vi none = vi_set1(0);
  // Tiles start at multiples of 16 and rows are padded to 16, so whole groups cover the tile.
  const int x_end = (w.rect.x1 + kLanes - 1) & ~(kLanes - 1);
  // The buffers, read once (every store below may alias w as far as the compiler knows).
  uint32_t* const colour_buffer = w.target.color;
  float* const depth_buffer = w.target.depth;
  uint32_t* const overdraw_buffer = w.target.overdraw;
  for (int y = w.rect.y0; y < w.rect.y1; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * w.target.stride;
    for (int x = w.rect.x0; x < x_end; x += kLanes) {
      if constexpr (Streaming) {
        if constexpr (Colour) stream_i(colour_buffer + row + x, color);
        if constexpr (Depth) {
          stream_f(depth_buffer + row + x, zero);
          if (overdraw_buffer) stream_i(overdraw_buffer + row + x, none);
        }
      } else {
        if constexpr (Colour) store_i(colour_buffer + row + x, color);
        if constexpr (Depth) {
          store_f(depth_buffer + row + x, zero);
          if (overdraw_buffer) store_i(overdraw_buffer + row + x, none);
        }
      }
    }
  }
  if constexpr (Streaming) _mm_sfence();  // order the streamed lines before the tile is reported done
}

}  // namespace

void raster_tile(const TileWork& work, RasterCounters& counters) {
  // Deferred shading (see shade_deferred) for textured and Phong-lit draws (kDefers), where there
  // is scratch for the tile. Texel fetches miss the caches and per-pixel lighting costs a square
  // root and a division, and shading whole vectors once per pixel pays for leaving what they need:
  // the small triangles of a mesh fill few lanes of the blocks they are drawn in (bunny-1080p, AVX2:
  // 7 pixels shaded a triangle, 2.4 blocks of 8). Measured, interleaved, one thread: sphere,
  // textured, Stage/raster avx512 10.1 -> 8.7 ms deferred; bunny, Phong untextured, Stage/raster
  // sse41 3.60 -> 3.43, avx2 2.13 -> 1.96, avx512 1.48 -> 1.43 (8 rounds). Gouraud and flat draws
  // cost little per pixel and do not defer: bunny-1080p Gouraud 3.76 -> 3.83 ms, flat 3.44 -> 3.50
  // deferred (AVX2, `tilerast render --frames 150`, 3 rounds). A change of draw state shades what
  // is waiting first, and so does running out of triangle numbers, so later fragments still replace
  // earlier ones in submission order.
  const bool can_defer = work.scratch != nullptr && work.rect.x1 - work.rect.x0 <= kDeferredTile &&
                         work.rect.y1 - work.rect.y0 <= kDeferredTile;
  DeferredTile deferred_tile{};
  if (can_defer) {
    deferred_tile.words = reinterpret_cast<uint32_t*>(work.scratch);
    deferred_tile.values = reinterpret_cast<float*>(work.scratch + kDeferredValueOffset);
    deferred_tile.triangles = reinterpret_cast<const ScreenTriangle**>(work.scratch + kDeferredValueOffset + kDeferredValueBytes);
    deferred_tile.clear_color = work.clear_color;
  }
  // Where draws may defer, the colour clear is put off: the first shading pass writes the clear
  // colour itself where no fragment waits, one plain store per pixel instead of the clear's store
  // and the pass's load and store. A draw that writes colour as it goes (untextured) clears it
  // first, and so does the end of a tile that never shaded.
  if (work.clear) {
    if (work.bin_count == 0) clear_tile<true, true, true>(work);
    else if (!can_defer) clear_tile<false, true, true>(work);
    else {
      clear_tile<false, false, true>(work);
      deferred_tile.clear_pending = true;
    }
  }
  auto clear_colour_now = [&] {
    clear_tile<false, true, false>(work);
    deferred_tile.clear_pending = false;
  };
  const DrawState* last_state = nullptr;
  DrawFn draw = nullptr;
  ShadeFn shade = nullptr;          // the current state's second pass, when it defers
  DeferredTile* deferred = nullptr;  // &deferred_tile while the current state (and its fragments) defers
  for (int b = 0; b < work.bin_count; ++b) {
    const BinRange& bin = work.bins[b];
    for (uint32_t i = 0; i < bin.count;) {
      const DrawState* ds = &work.draws[binned_triangle(bin.arena, bin.refs[i])->draw];
      if (ds != last_state) {
        if (deferred) shade(*last_state, work.target, work.rect, *deferred);
        draw = select_draw<DrawKernel>(*ds);
        const bool defer = can_defer && defers(*ds);
        shade = defer ? select_draw<ShadeKernel>(*ds) : nullptr;
        deferred = defer ? &deferred_tile : nullptr;
        if (!defer && deferred_tile.clear_pending) clear_colour_now();
        last_state = ds;
      }
      i = draw(bin, i, *ds, work, counters, deferred);
    }
  }
  if (deferred) shade(*last_state, work.target, work.rect, *deferred);
  if (deferred_tile.clear_pending) clear_colour_now();
}
