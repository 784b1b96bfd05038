#pragma once
// Camera: a look-at view and a perspective or orthographic projection (OpenGL clip conventions:
// -w <= x, y, z <= w; right-handed, looking down -Z in view space). View, projection and frustum
// planes are recomputed by each setter, so a const Camera is never written: one Scene may be drawn
// by several Renderers on several threads at once. (They had been computed by the first const
// accessor after a change, a write through `mutable` that such threads raced on.) The aspect
// ratio is the caller's: width / height of the framebuffer it draws into.
#include <array>

#include <glm/glm.hpp>

namespace tr {

enum class Projection { Perspective, Orthographic };

class Camera {
 public:
  Camera() { update(); }  // at (0, 0, 2.5) looking at the origin, 60 degrees, aspect 1, near 0.1, far 100
  void look_at(const glm::vec3& eye, const glm::vec3& target, const glm::vec3& up);
  // Vertical field of view in degrees.
  void set_perspective(float fov_y_deg, float aspect, float near, float far);
  // Vertical extent of the view volume in world units (width = height * aspect).
  void set_orthographic(float height, float aspect, float near, float far);
  void set_projection(Projection p);  // switch kind, keeping the other parameters
  void set_aspect(float aspect);

  Projection projection_kind() const { return kind_; }
  const glm::vec3& eye() const { return eye_; }
  float near_plane() const { return near_; }
  float far_plane() const { return far_; }

  const glm::mat4& view() const { return view_; }
  const glm::mat4& projection() const { return proj_; }
  const glm::mat4& view_projection() const { return view_proj_; }
  // World-space planes (a, b, c, d): a point p is inside when dot(abc, p) + d >= 0, with abc of unit
  // length. Order: left, right, bottom, top, near, far.
  const std::array<glm::vec4, 6>& frustum_planes() const { return planes_; }

 private:
  void update();

  Projection kind_ = Projection::Perspective;
  glm::vec3 eye_{0.0f, 0.0f, 2.5f}, target_{0.0f}, up_{0.0f, 1.0f, 0.0f};
  float fov_y_deg_ = 60.0f, ortho_height_ = 2.0f, aspect_ = 1.0f, near_ = 0.1f, far_ = 100.0f;

  glm::mat4 view_{1.0f}, proj_{1.0f}, view_proj_{1.0f};
  std::array<glm::vec4, 6> planes_{};
};

}  // namespace tr
