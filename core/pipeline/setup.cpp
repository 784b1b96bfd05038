#include "pipeline/setup.h"

#include <algorithm>
#include <cmath>

#include "pipeline/fixed_point.h"

namespace tr {


SetupResult setup_triangle(const SetupInput& in, const SetupParams& p, ScreenTriangle* out) {
  // Facing first: most rejected triangles leave here (the signed area does not depend on which
  // vertex comes first, so it is taken before the rotation below).
  {
    const int32_t x[3] = {in.v[0].x, in.v[1].x, in.v[2].x}, y[3] = {in.v[0].y, in.v[1].y, in.v[2].y};
    const int64_t area2 = signed_area2(x, y);
    if (area2 == 0) return SetupResult::Degenerate;
    const bool front = area2 < 0;
    if ((p.cull == CullMode::Back && !front) || (p.cull == CullMode::Front && front)) return SetupResult::Backface;
  }
  // Canonical rotation: start at the minimum (y, x). Rotation keeps the winding.
  int first = 0;
  for (int i = 1; i < 3; ++i) {
    const ProjectedVertex& a = in.v[i];
    const ProjectedVertex& b = in.v[first];
    if (a.y < b.y || (a.y == b.y && a.x < b.x)) first = i;
  }
  const int order[3] = {first, first == 2 ? 0 : first + 1, first == 0 ? 2 : first - 1};
  ScreenTriangle& t = *out;
  for (int i = 0; i < 3; ++i) {
    t.x[i] = in.v[order[i]].x;
    t.y[i] = in.v[order[i]].y;
  }

  const int32_t min_x = std::min({t.x[0], t.x[1], t.x[2]}), max_x = std::max({t.x[0], t.x[1], t.x[2]});
  const int32_t min_y = t.y[0], max_y = std::max(t.y[1], t.y[2]);
  const int32_t bx0 = std::max(first_centre_at_or_after(min_x), 0);
  const int32_t bx1 = std::min(first_centre_at_or_after(max_x), p.viewport.width);
  const int32_t by0 = std::max(first_centre_at_or_after(min_y), 0);
  const int32_t by1 = std::min(first_centre_at_or_after(max_y), p.viewport.height);
  if (bx0 >= bx1 || by0 >= by1) return SetupResult::Empty;
  t.bx0 = static_cast<int16_t>(bx0);
  t.by0 = static_cast<int16_t>(by0);
  t.bx1 = static_cast<int16_t>(bx1);
  t.by1 = static_cast<int16_t>(by1);
  t.draw = p.draw;
  t.plane_count = static_cast<uint8_t>(p.varying_count + (p.constant ? 1 : 0));
  t.flags = 0;

  // Planes a(px, py) = c + dx * px + dy * py over local pixel coordinates (origin at the bounding
  // box's top-left pixel corner), solved in double from the snapped positions. The solve's
  // coefficients are shared by every attribute: dx = da1 * kx1 + da2 * kx2, dy = da1 * ky1 + da2 * ky2.
  const double px0 = t.x[0] / double(kSubpixelOne) - bx0, py0 = t.y[0] / double(kSubpixelOne) - by0;
  const double e1x = (double(t.x[1]) - t.x[0]) / kSubpixelOne, e1y = (double(t.y[1]) - t.y[0]) / kSubpixelOne;
  const double e2x = (double(t.x[2]) - t.x[0]) / kSubpixelOne, e2y = (double(t.y[2]) - t.y[0]) / kSubpixelOne;
  const double inv_det = 1.0 / (e1x * e2y - e2x * e1y);
  const double kx1 = e2y * inv_det, kx2 = -e1y * inv_det, ky1 = -e2x * inv_det, ky2 = e1x * inv_det;
  auto solve = [&](double a0, double a1, double a2) {
    const double da1 = a1 - a0, da2 = a2 - a0;
    const double dx = da1 * kx1 + da2 * kx2, dy = da1 * ky1 + da2 * ky2;
    return Plane{static_cast<float>(a0 - dx * px0 - dy * py0), static_cast<float>(dx), static_cast<float>(dy)};
  };
  const ProjectedVertex& v0 = in.v[order[0]];
  const ProjectedVertex& v1 = in.v[order[1]];
  const ProjectedVertex& v2 = in.v[order[2]];
  t.depth = solve(v0.depth, v1.depth, v2.depth);
  Plane* planes = t.planes();
  const float* a0 = in.var[order[0]];
  const float* a1 = in.var[order[1]];
  const float* a2 = in.var[order[2]];
  // Under perspective the planes carry a/w, which is affine in screen space.
  const double w0 = p.perspective ? v0.inv_w : 1.0, w1 = p.perspective ? v1.inv_w : 1.0, w2 = p.perspective ? v2.inv_w : 1.0;
  for (int k = 0; k < p.varying_count; ++k) planes[k] = solve(a0[k] * w0, a1[k] * w1, a2[k] * w2);
  if (p.constant) planes[p.varying_count] = {p.constant[0], p.constant[1], p.constant[2]};
  return SetupResult::Ok;
}

}  // namespace tr
