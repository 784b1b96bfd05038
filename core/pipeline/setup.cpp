#include "pipeline/setup.h"

#include <algorithm>
#include <cmath>

#include "pipeline/fixed_point.h"

namespace tr {

ProjectedVertex project_vertex(const glm::vec4& clip, const Viewport& vp, bool perspective) {
  const float inv_w = 1.0f / clip.w;
  const float nx = clip.x * inv_w, ny = clip.y * inv_w, nz = clip.z * inv_w;
  const float sx = (nx * 0.5f + 0.5f) * static_cast<float>(vp.width);
  const float sy = (0.5f - ny * 0.5f) * static_cast<float>(vp.height);
  ProjectedVertex v;
  v.x = static_cast<int32_t>(std::lrint(sx * static_cast<float>(kSubpixelOne)));
  v.y = static_cast<int32_t>(std::lrint(sy * static_cast<float>(kSubpixelOne)));
  v.inv_w = perspective ? inv_w : 1.0f;
  v.depth = perspective ? inv_w : 1.0f - (nz * 0.5f + 0.5f);
  return v;
}

namespace {

// a(px, py) = c + dx * px + dy * py through three points (local pixel coordinates), in double.
Plane solve_plane(const double px[3], const double py[3], double a0, double a1, double a2, double inv_det) {
  const double e1x = px[1] - px[0], e1y = py[1] - py[0], e2x = px[2] - px[0], e2y = py[2] - py[0];
  const double da1 = a1 - a0, da2 = a2 - a0;
  const double dx = (da1 * e2y - da2 * e1y) * inv_det;
  const double dy = (da2 * e1x - da1 * e2x) * inv_det;
  const double c = a0 - dx * px[0] - dy * py[0];
  return {static_cast<float>(c), static_cast<float>(dx), static_cast<float>(dy)};
}

}  // namespace

SetupResult setup_triangle(const SetupInput& in, const SetupParams& p, ScreenTriangle* out) {
  // Canonical rotation: start at the minimum (y, x). Rotation keeps the winding.
  int first = 0;
  for (int i = 1; i < 3; ++i) {
    const ProjectedVertex& a = in.v[i];
    const ProjectedVertex& b = in.v[first];
    if (a.y < b.y || (a.y == b.y && a.x < b.x)) first = i;
  }
  int order[3] = {first, (first + 1) % 3, (first + 2) % 3};
  ScreenTriangle& t = *out;
  for (int i = 0; i < 3; ++i) {
    t.x[i] = in.v[order[i]].x;
    t.y[i] = in.v[order[i]].y;
  }
  const int64_t area2 = signed_area2(t.x, t.y);
  if (area2 == 0) return SetupResult::Degenerate;
  const bool front = area2 < 0;
  if ((p.cull == CullMode::Back && !front) || (p.cull == CullMode::Front && front)) return SetupResult::Backface;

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

  // Planes over local pixel coordinates (origin at the bounding box's top-left pixel corner).
  double px[3], py[3];
  for (int i = 0; i < 3; ++i) {
    px[i] = t.x[i] / double(kSubpixelOne) - bx0;
    py[i] = t.y[i] / double(kSubpixelOne) - by0;
  }
  const double det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
  const double inv_det = 1.0 / det;
  const ProjectedVertex& v0 = in.v[order[0]];
  const ProjectedVertex& v1 = in.v[order[1]];
  const ProjectedVertex& v2 = in.v[order[2]];
  t.depth = solve_plane(px, py, v0.depth, v1.depth, v2.depth, inv_det);
  Plane* planes = t.planes();
  const float* a0 = in.var[order[0]];
  const float* a1 = in.var[order[1]];
  const float* a2 = in.var[order[2]];
  for (int k = 0; k < p.varying_count; ++k) {
    // Under perspective the planes carry a/w, which is affine in screen space.
    const double w0 = p.perspective ? v0.inv_w : 1.0, w1 = p.perspective ? v1.inv_w : 1.0,
                 w2 = p.perspective ? v2.inv_w : 1.0;
    planes[k] = solve_plane(px, py, a0[k] * w0, a1[k] * w1, a2[k] * w2, inv_det);
  }
  if (p.constant) planes[p.varying_count] = {p.constant[0], p.constant[1], p.constant[2]};
  return SetupResult::Ok;
}

}  // namespace tr
