#include "scene/model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

namespace tr {

namespace {

// Rounds a non-negative double up to the next float, so that a float radius still contains the
// farthest vertex after rounding.
float round_up_to_float(double v) {
  float f = static_cast<float>(v);
  if (static_cast<double>(f) < v) f = std::nextafter(f, INFINITY);
  return f;
}

}  // namespace

void Model::update_bounds() {
  const auto& pos = mesh.positions;
  if (pos.empty()) {
    bbox_min = bbox_max = glm::vec3(0.0f);
    bounds = {};
    return;
  }
  glm::vec3 lo = pos[0], hi = pos[0];
  for (const glm::vec3& p : pos) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  bbox_min = lo;
  bbox_max = hi;

  const glm::dvec3 c = (glm::dvec3(lo) + glm::dvec3(hi)) * 0.5;
  double max_sq = 0.0;
  for (const glm::vec3& p : pos) {
    const glm::dvec3 d = glm::dvec3(p) - c;
    max_sq = std::max(max_sq, d.x * d.x + d.y * d.y + d.z * d.z);
  }
  bounds.center = glm::vec3(c);
  // The float centre can differ from c by rounding; widen the radius by that difference.
  const glm::dvec3 dc = glm::dvec3(bounds.center) - c;
  bounds.radius = round_up_to_float(std::sqrt(max_sq) + std::sqrt(dc.x * dc.x + dc.y * dc.y + dc.z * dc.z));
}

void normalize_placement(Model& model) {
  auto& pos = model.mesh.positions;
  if (pos.empty()) return;
  model.update_bounds();
  const glm::dvec3 c = (glm::dvec3(model.bbox_min) + glm::dvec3(model.bbox_max)) * 0.5;
  double max_sq = 0.0;
  for (const glm::vec3& p : pos) {
    const glm::dvec3 d = glm::dvec3(p) - c;
    max_sq = std::max(max_sq, d.x * d.x + d.y * d.y + d.z * d.z);
  }
  const double max_dist = std::sqrt(max_sq);
  // A single point (or all vertices at one place) cannot be scaled to unit size; only centre it.
  const double scale = (max_dist > 0.0 && std::isfinite(max_dist)) ? 1.0 / max_dist : 1.0;
  for (glm::vec3& p : pos) p = glm::vec3((glm::dvec3(p) - c) * scale);
  model.update_bounds();
}

glm::mat4 Transform::matrix() const {
  // Each angle reduced to [0, 360) first, so that angles a whole turn apart give the same matrix:
  // in radians, 36010 degrees had drifted from 10 through the rounding of the product (canonical
  // frame 36010 differed from frame 10 in 22 pixels). fmod is exact but keeps the sign (-350 stayed
  // -350, a different product from 10's), so a negative remainder takes a turn more; that sum is
  // the one a + 360 would round to, and where it rounds to 360 itself it is 0. In [0, 360) nothing
  // changes.
  auto radians = [](float deg) {
    float r = std::fmod(deg, 360.0f);
    if (r < 0.0f) r += 360.0f;
    if (r >= 360.0f) r = 0.0f;
    return glm::radians(r);
  };
  glm::mat4 m = glm::translate(glm::mat4(1.0f), translation);
  m = glm::rotate(m, radians(rotation_deg.z), glm::vec3(0.0f, 0.0f, 1.0f));
  m = glm::rotate(m, radians(rotation_deg.y), glm::vec3(0.0f, 1.0f, 0.0f));
  m = glm::rotate(m, radians(rotation_deg.x), glm::vec3(1.0f, 0.0f, 0.0f));
  return glm::scale(m, scale);
}

BoundingSphere ModelInstance::world_bounds() const {
  if (!model) return {};
  const glm::vec4 c = transform.matrix() * glm::vec4(model->bounds.center, 1.0f);
  const glm::vec3 s = glm::abs(transform.scale);
  const float max_scale = std::max(s.x, std::max(s.y, s.z));
  // Slack for the float rounding of the transformed centre and vertices (relative to the radius
  // and to the distance from the origin, where rounding errors grow).
  constexpr float kEps = 4.0f * std::numeric_limits<float>::epsilon();
  const float far = std::abs(c.x) + std::abs(c.y) + std::abs(c.z);
  return {glm::vec3(c), model->bounds.radius * max_scale * (1.0f + kEps) + far * kEps};
}

}  // namespace tr
