#include "scene/camera.h"

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace tr {

namespace {

// glm::perspectiveRH_NO, operation for operation (the same bits), without its assert on the
// aspect ratio: in builds without NDEBUG a NaN or epsilon aspect from a caller aborted the
// program. Any garbage here only makes non-finite clip coordinates, which the pipeline drops.
glm::mat4 perspective_rh_no(float fovy, float aspect, float z_near, float z_far) {
  const float tan_half_fovy = std::tan(fovy / 2.0f);
  glm::mat4 m(0.0f);
  m[0][0] = 1.0f / (aspect * tan_half_fovy);
  m[1][1] = 1.0f / tan_half_fovy;
  m[2][2] = -(z_far + z_near) / (z_far - z_near);
  m[2][3] = -1.0f;
  m[3][2] = -(2.0f * z_far * z_near) / (z_far - z_near);
  return m;
}

}  // namespace

void Camera::look_at(const glm::vec3& eye, const glm::vec3& target, const glm::vec3& up) {
  eye_ = eye;
  target_ = target;
  up_ = up;
  update();
}

void Camera::set_perspective(float fov_y_deg, float aspect, float near, float far) {
  kind_ = Projection::Perspective;
  fov_y_deg_ = fov_y_deg;
  aspect_ = aspect;
  near_ = near;
  far_ = far;
  update();
}

void Camera::set_orthographic(float height, float aspect, float near, float far) {
  kind_ = Projection::Orthographic;
  ortho_height_ = height;
  aspect_ = aspect;
  near_ = near;
  far_ = far;
  update();
}

void Camera::set_projection(Projection p) {
  kind_ = p;
  update();
}

void Camera::set_aspect(float aspect) {
  aspect_ = aspect;
  update();
}

void Camera::update() {
  view_ = glm::lookAtRH(eye_, target_, up_);
  if (kind_ == Projection::Perspective) {
    proj_ = perspective_rh_no(glm::radians(fov_y_deg_), aspect_, near_, far_);
  } else {
    float h = ortho_height_ * 0.5f, w = h * aspect_;
    proj_ = glm::orthoRH_NO(-w, w, -h, h, near_, far_);
  }
  view_proj_ = proj_ * view_;
  // Gribb-Hartmann: the planes of the clip volume pulled back to world space through view_proj.
  const glm::mat4 m = glm::transpose(view_proj_);
  planes_ = {m[3] + m[0], m[3] - m[0], m[3] + m[1], m[3] - m[1], m[3] + m[2], m[3] - m[2]};
  for (auto& p : planes_) p /= glm::length(glm::vec3(p));
}

}  // namespace tr
