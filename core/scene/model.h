#pragma once
// Model (loaded once, shared) and ModelInstance (where one copy of it stands in the world).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "mesh.h"
#include "texture.h"

namespace tr {

struct Material {
  std::string name = "default";
  glm::vec3 diffuse{204.0f / 255.0f, 178.0f / 255.0f, 153.0f / 255.0f};  // Kd; SCENES.md's base colour
  std::shared_ptr<const Texture> texture;  // map_Kd, or null
};

struct BoundingSphere {
  glm::vec3 center{0.0f};
  float radius = 0.0f;
};

struct Model {
  std::string source;  // file or generator name, for messages
  Mesh mesh;
  std::vector<Material> materials;  // at least one
  glm::vec3 bbox_min{0.0f}, bbox_max{0.0f};
  BoundingSphere bounds;  // model space, contains every vertex
  // Where the mesh's (0, 0, 0) lies in the file's coordinates: (0, 0, 0) but for a model far from
  // the origin for its size, which load_obj moves next to it so that its float positions keep
  // their precision (obj_loader.cpp, kFarOrigin).
  glm::dvec3 origin{0.0};

  // Recomputes bbox and bounds from the mesh.
  void update_bounds();
};

// SCENES.md's placement: the bbox centre moves to the origin, then a uniform scale makes the
// largest distance from the origin to any vertex 1.0. Applied to the mesh itself.
void normalize_placement(Model& model);

// T * R * S with R = Rz * Ry * Rx (Euler angles in degrees at the API, each taken modulo 360, so
// angles a whole turn apart give the same matrix).
struct Transform {
  glm::vec3 translation{0.0f};
  glm::vec3 rotation_deg{0.0f};
  glm::vec3 scale{1.0f};

  glm::mat4 matrix() const;
};

struct ModelInstance {
  const Model* model = nullptr;  // borrowed: must outlive the frames that draw it (null: nothing drawn)
  Transform transform;
  std::optional<Material> material_override;  // replaces every material of the model

  // The model's bounding sphere carried to world space (centre transformed, radius scaled by the
  // largest axis scale), so it still contains every transformed vertex.
  BoundingSphere world_bounds() const;
};

}  // namespace tr
