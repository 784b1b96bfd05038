// The vertex stage's position and normal loops, width-neutral. Included by vertex_stage.cpp (SSE2,
// four vertices a step) and simd/vertex_avx2.cpp (AVX2, eight), each inside its own namespace and
// after its struct V of vector operations:
//   F, I          float and 32-bit integer vectors of V::kLanes lanes
//   set1, zero, add, sub, mul, div, lt, eq, and_f     float arithmetic; lt/eq give all-ones lanes
//   set1_i, and_i, or_i, andnot_i (~a & b), eq_i, store_i, as_i, as_f, round_i (to nearest even)
//   load_xyz      V::kLanes packed glm::vec3 into x, y and z lanes
//   store_screen  x, y, depth, inv_w lanes into V::kLanes ProjectedVertex records
//   store_normal  x, y, z lanes into three floats per vertex at a stride
// Every lane does the scalar loop's IEEE operations in the same order (no FMA: the build has
// -ffp-contract=off and these are separate mul/add), and the rounding conversion rounds to nearest
// even as lrint does in the default rounding mode, so every width gives the scalar loop's bits.
// Lanes the scalar loop would not project (clipped or invalid) get a screen position too; nothing
// reads it. Each loop returns the first vertex it left for a narrower loop.

template <class V>
std::size_t position_loop(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  using F = typename V::F;
  using I = typename V::I;
  const glm::mat4& mm = p.xf.mvp;
  F m[4][4];
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m[c][r] = V::set1(mm[c][r]);
  const F zero = V::zero(), half = V::set1(0.5f), one = V::set1(1.0f);
  const F gx = V::set1(p.guard.gx), gy = V::set1(p.guard.gy);
  const F width = V::set1(static_cast<float>(p.viewport.width)), height = V::set1(static_cast<float>(p.viewport.height));
  const F limit = V::set1(kMaxProjectedPixels), subpixel = V::set1(static_cast<float>(kSubpixelOne));
  const F abs_mask = V::as_f(V::set1_i(0x7fffffff));
  const I invalid = V::set1_i(static_cast<int>(kVertexInvalid)), clip_bits = V::set1_i(static_cast<int>(kOutClip));
  const I int_min = V::set1_i(INT32_MIN), all = V::set1_i(-1), none = V::set1_i(0);
  auto bit = [](F cond, uint32_t b) { return V::and_i(V::as_i(cond), V::set1_i(static_cast<int>(b))); };
  auto out_if_negative = [&](F value, uint32_t b) { return bit(V::lt(value, zero), b); };
  const float* src = reinterpret_cast<const float*>(mesh.positions.data());
  static_assert(sizeof(glm::vec3) == 12, "positions are packed xyz");
  static_assert(sizeof(ProjectedVertex) == 16, "screen positions are four 32-bit words");

  std::size_t v = begin;
  for (; v + V::kLanes <= end; v += V::kLanes) {
    F x, y, z;
    V::load_xyz(src + 3 * v, x, y, z);
    F k[4];
    for (int r = 0; r < 4; ++r) k[r] = V::add(V::add(V::mul(m[0][r], x), V::mul(m[1][r], y)), V::add(V::mul(m[2][r], z), m[3][r]));
    const F cx = k[0], cy = k[1], cz = k[2], cw = k[3];
    // Any NaN or infinity makes this sum NaN, which compares unequal to 0.
    const F finite = V::eq(V::add(V::add(V::add(V::mul(cx, zero), V::mul(cy, zero)), V::mul(cz, zero)), V::mul(cw, zero)), zero);
    const F gw = V::mul(gx, cw), hw = V::mul(gy, cw);
    I code = V::or_i(V::or_i(out_if_negative(V::add(cx, cw), kOutLeft), out_if_negative(V::sub(cw, cx), kOutRight)),
                     V::or_i(out_if_negative(V::add(cy, cw), kOutBottom), out_if_negative(V::sub(cw, cy), kOutTop)));
    code = V::or_i(code, V::or_i(out_if_negative(V::add(cz, cw), kOutNear), out_if_negative(V::sub(cw, cz), kOutFar)));
    code = V::or_i(code, V::or_i(out_if_negative(V::add(cx, gw), kOutGuardLeft), out_if_negative(V::sub(gw, cx), kOutGuardRight)));
    code = V::or_i(code, V::or_i(out_if_negative(V::add(cy, hw), kOutGuardBottom), out_if_negative(V::sub(hw, cy), kOutGuardTop)));

    // project_vertex, lane by lane.
    const F inv_w = V::div(one, cw);
    const F nx = V::mul(cx, inv_w), ny = V::mul(cy, inv_w), nz = V::mul(cz, inv_w);
    const F sx = V::mul(V::add(V::mul(nx, half), half), width);
    const F sy = V::mul(V::sub(half, V::mul(ny, half)), height);
    const I in_range = V::as_i(V::and_f(V::lt(V::and_f(sx, abs_mask), limit), V::lt(V::and_f(sy, abs_mask), limit)));
    const I ix = V::or_i(V::and_i(in_range, V::round_i(V::mul(sx, subpixel))), V::andnot_i(in_range, int_min));
    const I iy = V::or_i(V::and_i(in_range, V::round_i(V::mul(sy, subpixel))), V::andnot_i(in_range, int_min));
    const F depth = p.perspective ? inv_w : V::sub(one, V::add(V::mul(nz, half), half));
    const F w_out = p.perspective ? inv_w : one;

    // Invalid: not finite, or unclipped but projected out of range.
    const I unclipped = V::eq_i(V::and_i(code, clip_bits), none);
    const I bad = V::or_i(V::andnot_i(V::as_i(finite), all), V::andnot_i(in_range, unclipped));
    code = V::or_i(V::and_i(bad, invalid), V::andnot_i(bad, code));
    V::store_i(out.outcode.data() + v, code);
    V::store_screen(out.screen.data() + v, V::as_f(ix), V::as_f(iy), depth, w_out);
  }
  return v;
}

// Normals through the normal matrix, as glm's mat3 * vec3 does them ((m0 x + m1 y) + m2 z per
// component).
template <class V>
std::size_t normal_loop(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  using F = typename V::F;
  const glm::mat3& nm = p.xf.normal;
  F m[3][3];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) m[c][r] = V::set1(nm[c][r]);
  const float* src = reinterpret_cast<const float*>(mesh.normals.data());
  const std::size_t stride = static_cast<std::size_t>(out.var_count);
  float* var = out.var.data() + p.layout.normal;
  std::size_t v = begin;
  for (; v + V::kLanes <= end; v += V::kLanes) {
    F x, y, z;
    V::load_xyz(src + 3 * v, x, y, z);
    F n[3];
    for (int r = 0; r < 3; ++r) n[r] = V::add(V::add(V::mul(m[0][r], x), V::mul(m[1][r], y)), V::mul(m[2][r], z));
    V::store_normal(var + v * stride, stride, n[0], n[1], n[2]);
  }
  return v;
}
