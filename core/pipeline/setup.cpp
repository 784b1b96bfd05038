#include "pipeline/setup.h"

#include <algorithm>
#include <cmath>

#include <emmintrin.h>

#include "pipeline/edge_function.h"
#include "pipeline/fixed_point.h"

namespace tr {

namespace {

// Whether the snapped triangle covers one of the (at most kProbedCentres) pixel centres of its box
// of `w` columns, by the coverage definition itself, so exactly the triangles that would draw
// nothing go (kProbedCentres). (Inlined into setup_triangle: called there, it cost sphere-1m's
// frame 2.5% on the scalar backend.)
inline __attribute__((always_inline)) bool covers_a_centre(const ScreenTriangle& t, int w, int centres) {
  const EdgeFunctions e = make_edge_functions(t.x, t.y);
  for (int k = 0; k < centres; ++k)
    if (e.covers_pixel(t.bx0 + k % w, t.by0 + k / w)) return true;
  return false;
}

// Plane coefficients from the three vertex values of an attribute (see setup_triangle).
class PlaneSolver {
 public:
  PlaneSolver(double kx1, double kx2, double ky1, double ky2, double px0, double py0)
      : k1_(_mm_set_pd(ky1, kx1)), k2_(_mm_set_pd(ky2, kx2)), kx1_(_mm_set1_pd(kx1)), kx2_(_mm_set1_pd(kx2)),
        ky1_(_mm_set1_pd(ky1)), ky2_(_mm_set1_pd(ky2)), p0_(_mm_set_pd(py0, px0)), px0_(_mm_set1_pd(px0)), py0_(_mm_set1_pd(py0)) {}

  // One attribute: [dx, dy] in one register.
  Plane one(double a0, double a1, double a2) const {
    const double da1 = a1 - a0, da2 = a2 - a0;
    const __m128d d = _mm_add_pd(_mm_mul_pd(_mm_set1_pd(da1), k1_), _mm_mul_pd(_mm_set1_pd(da2), k2_));
    const __m128d t = _mm_mul_pd(d, p0_);  // [dx * px0, dy * py0]
    const double c = (a0 - _mm_cvtsd_f64(t)) - _mm_cvtsd_f64(_mm_unpackhi_pd(t, t));
    const __m128 df = _mm_cvtpd_ps(d);
    Plane pl;
    pl.c = static_cast<float>(c);
    pl.dx = _mm_cvtss_f32(df);
    pl.dy = _mm_cvtss_f32(_mm_shuffle_ps(df, df, _MM_SHUFFLE(1, 1, 1, 1)));
    return pl;
  }

  // Attributes k and k + 1 (values a*[0..1], each times its vertex's w): one per lane.
  void two(const float* a0, const float* a1, const float* a2, double w0, double w1, double w2, Plane* out) const {
    const __m128d v0 = _mm_mul_pd(load2(a0), _mm_set1_pd(w0));
    const __m128d v1 = _mm_mul_pd(load2(a1), _mm_set1_pd(w1));
    const __m128d v2 = _mm_mul_pd(load2(a2), _mm_set1_pd(w2));
    const __m128d da1 = _mm_sub_pd(v1, v0), da2 = _mm_sub_pd(v2, v0);
    const __m128d dx = _mm_add_pd(_mm_mul_pd(da1, kx1_), _mm_mul_pd(da2, kx2_));
    const __m128d dy = _mm_add_pd(_mm_mul_pd(da1, ky1_), _mm_mul_pd(da2, ky2_));
    const __m128d c = _mm_sub_pd(_mm_sub_pd(v0, _mm_mul_pd(dx, px0_)), _mm_mul_pd(dy, py0_));
    const __m128 cf = _mm_cvtpd_ps(c), dxf = _mm_cvtpd_ps(dx), dyf = _mm_cvtpd_ps(dy);
    const __m128 c_dx = _mm_unpacklo_ps(cf, dxf);  // c_k, dx_k, c_k+1, dx_k+1
    float* f = &out[0].c;                          // Plane is three packed floats
    _mm_storel_pi(reinterpret_cast<__m64*>(f), c_dx);
    _mm_store_ss(f + 2, dyf);
    _mm_storeh_pi(reinterpret_cast<__m64*>(f + 3), c_dx);
    _mm_store_ss(f + 5, _mm_shuffle_ps(dyf, dyf, _MM_SHUFFLE(1, 1, 1, 1)));
  }

 private:
  static __m128d load2(const float* a) { return _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(a)))); }

  __m128d k1_, k2_, kx1_, kx2_, ky1_, ky2_, p0_, px0_, py0_;
};
static_assert(sizeof(Plane) == 12, "planes are three packed floats");

}  // namespace

bool covers_no_centre(const ScreenTriangle& t, int box_width, int centres) { return !covers_a_centre(t, box_width, centres); }

SetupResult setup_triangle(const SetupInput& in, const SetupParams& p, ScreenTriangle* out) {
  // Facing first: most rejected triangles leave here (the signed area does not depend on which
  // vertex comes first, so it is taken before the rotation below). The primitive stage has taken it
  // already for the triangles it did not clip.
  int64_t area2 = in.area2;
  if (area2 == 0) {
    const int32_t in_x[3] = {in.v[0].x, in.v[1].x, in.v[2].x}, in_y[3] = {in.v[0].y, in.v[1].y, in.v[2].y};
    area2 = signed_area2(in_x, in_y);
    if (area2 == 0) return SetupResult::Degenerate;
  }
  const bool front = area2 < 0;
  if ((p.cull == CullMode::Back && !front) || (p.cull == CullMode::Front && front)) return SetupResult::Backface;
  // Canonical rotation: start at the minimum (y, x). Rotation keeps the winding. The vertices are
  // copied to locals first: `out` might alias `in` as far as the compiler knows, and every store to
  // the triangle would otherwise force the inputs to be read again.
  auto before = [](const ProjectedVertex& a, const ProjectedVertex& b) { return a.y < b.y || (a.y == b.y && a.x < b.x); };
  int first = before(in.v[1], in.v[0]) ? 1 : 0;
  if (before(in.v[2], in.v[first])) first = 2;
  const int second = first == 2 ? 0 : first + 1, third = first == 0 ? 2 : first - 1;
  const ProjectedVertex v0 = in.v[first], v1 = in.v[second], v2 = in.v[third];
  const float* a0 = in.var[first];
  const float* a1 = in.var[second];
  const float* a2 = in.var[third];

  const int32_t min_x = std::min({v0.x, v1.x, v2.x}), max_x = std::max({v0.x, v1.x, v2.x});
  const int32_t min_y = v0.y, max_y = std::max(v1.y, v2.y);
  const int32_t bx0 = std::max(first_centre_at_or_after(min_x), 0);
  const int32_t bx1 = std::min(first_centre_at_or_after(max_x), p.viewport.width);
  const int32_t by0 = std::max(first_centre_at_or_after(min_y), 0);
  const int32_t by1 = std::min(first_centre_at_or_after(max_y), p.viewport.height);
  if (bx0 >= bx1 || by0 >= by1) return SetupResult::Empty;
  ScreenTriangle& t = *out;
  t.x[0] = v0.x;
  t.x[1] = v1.x;
  t.x[2] = v2.x;
  t.y[0] = v0.y;
  t.y[1] = v1.y;
  t.y[2] = v2.y;
  t.bx0 = static_cast<int16_t>(bx0);
  t.by0 = static_cast<int16_t>(by0);
  t.bx1 = static_cast<int16_t>(bx1);
  t.by1 = static_cast<int16_t>(by1);
  t.draw = p.draw;
  t.plane_count = static_cast<uint8_t>(p.varying_count + (p.constant ? 1 : 0));
  t.flags = triangle_size_flags(std::max({max_x - v0.x, v0.x - min_x, max_y - v0.y}), area2);
  const int centres = (bx1 - bx0) * (by1 - by0);
  if (centres <= kProbedCentres && !covers_a_centre(t, bx1 - bx0, centres)) return SetupResult::Empty;

  // Planes a(px, py) = c + dx * px + dy * py over local pixel coordinates (origin at the bounding
  // box's top-left pixel corner), solved in double from the snapped positions. The solve's
  // coefficients are shared by every attribute: dx = da1 * kx1 + da2 * kx2, dy = da1 * ky1 + da2 * ky2,
  // and c = (a0 - dx * px0) - dy * py0. The SSE2 code below does exactly these double operations,
  // two attributes (or dx and dy) per register, so every backend sees the same plane bits.
  const double px0 = v0.x / double(kSubpixelOne) - bx0, py0 = v0.y / double(kSubpixelOne) - by0;
  const double e1x = (double(v1.x) - v0.x) / kSubpixelOne, e1y = (double(v1.y) - v0.y) / kSubpixelOne;
  const double e2x = (double(v2.x) - v0.x) / kSubpixelOne, e2y = (double(v2.y) - v0.y) / kSubpixelOne;
  const double inv_det = 1.0 / (e1x * e2y - e2x * e1y);
  const double kx1 = e2y * inv_det, kx2 = -e1y * inv_det, ky1 = -e2x * inv_det, ky2 = e1x * inv_det;
  const PlaneSolver solver(kx1, kx2, ky1, ky2, px0, py0);
  t.depth = solver.one(v0.depth, v1.depth, v2.depth);
  Plane* planes = t.planes();
  // Under perspective the planes carry a/w, which is affine in screen space.
  const double w0 = p.perspective ? v0.inv_w : 1.0, w1 = p.perspective ? v1.inv_w : 1.0, w2 = p.perspective ? v2.inv_w : 1.0;
  int k = 0;
  for (; k + 2 <= p.varying_count; k += 2) solver.two(a0 + k, a1 + k, a2 + k, w0, w1, w2, planes + k);
  if (k < p.varying_count) planes[k] = solver.one(a0[k] * w0, a1[k] * w1, a2[k] * w2);
  if (p.constant) planes[p.varying_count] = {p.constant[0], p.constant[1], p.constant[2]};
  return SetupResult::Ok;
}

}  // namespace tr
