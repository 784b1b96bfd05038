#pragma once
// Lights: an ambient term plus up to kMaxLights (8, draw_state.h) directional and as many point
// lights, summed per channel and clamped (colour = base * clamp(ambient + sum(light * max(0, n.l)),
// 0, 1)); Renderer::render refuses more.
#include <vector>

#include <glm/glm.hpp>

namespace tr {

struct DirectionalLight {
  glm::vec3 direction{1.0f, 1.0f, 1.0f};  // towards the light, world space (normalized on use)
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
};

struct PointLight {
  glm::vec3 position{0.0f};
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
};

struct Lights {
  glm::vec3 ambient{0.2f};
  std::vector<DirectionalLight> directional;
  std::vector<PointLight> point;
};

// SCENES.md: ambient 0.2, one white directional light of 0.8 from normalize(1, 1, 1).
inline Lights canonical_lights() {
  Lights l;
  l.ambient = glm::vec3(0.2f);
  l.directional.push_back({glm::vec3(1.0f, 1.0f, 1.0f), glm::vec3(1.0f), 0.8f});
  return l;
}

}  // namespace tr
