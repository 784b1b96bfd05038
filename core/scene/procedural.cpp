#include "scene/procedural.h"

#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

namespace tr {

namespace {

// The loader's limit, so that a generated mesh is never larger than a loadable one.
constexpr std::size_t kMaxTriangles = 50'000'000;

Material checker_material() {
  Material m;
  m.name = "checker";
  m.texture = std::make_shared<const Texture>(make_checker_texture());
  return m;
}

}  // namespace

Model make_uv_sphere(int slices, int rings) {
  if (slices < 3 || rings < 2) throw std::invalid_argument("uv sphere: needs at least 3 slices and 2 rings");
  const std::size_t tris = 2ull * static_cast<std::size_t>(slices) * static_cast<std::size_t>(rings);
  if (tris > kMaxTriangles) throw std::invalid_argument("uv sphere: too many triangles");

  Model model;
  model.source = "uv-sphere(" + std::to_string(slices) + "x" + std::to_string(rings) + ")";
  Mesh& mesh = model.mesh;
  const std::size_t row = static_cast<std::size_t>(slices) + 1;
  const std::size_t verts = (static_cast<std::size_t>(rings) + 1) * row;
  mesh.positions.reserve(verts);
  mesh.normals.reserve(verts);
  mesh.uvs.reserve(verts);
  for (int r = 0; r <= rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    // Exact poles (sin(pi) is not 0 in floating point), so the pole triangles really have zero area.
    const double st = (r == 0 || r == rings) ? 0.0 : std::sin(theta);
    const double ct = std::cos(theta);
    for (int s = 0; s <= slices; ++s) {
      // The seam column s = slices repeats s = 0 bit for bit, so the seam cannot crack.
      const double phi = 2.0 * std::numbers::pi * (s % slices) / slices;
      const glm::vec3 p(static_cast<float>(st * std::cos(phi)), static_cast<float>(ct),
                        static_cast<float>(-st * std::sin(phi)));
      mesh.positions.push_back(p);
      mesh.normals.push_back(p);
      mesh.uvs.emplace_back(static_cast<float>(static_cast<double>(s) / slices),
                            static_cast<float>(1.0 - static_cast<double>(r) / rings));
    }
  }

  mesh.indices.reserve(3 * tris);
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < slices; ++s) {
      const auto v = [&](int rr, int ss) { return static_cast<uint32_t>(rr * row + ss); };
      mesh.indices.insert(mesh.indices.end(), {v(r, s), v(r + 1, s), v(r + 1, s + 1)});
      mesh.indices.insert(mesh.indices.end(), {v(r, s), v(r + 1, s + 1), v(r, s + 1)});
    }
  }
  mesh.triangle_material.assign(tris, 0);
  model.materials.push_back(checker_material());
  model.update_bounds();
  return model;
}

Model make_quads64() {
  constexpr int kQuads = 64;
  Model model;
  model.source = "quads-64";
  Mesh& mesh = model.mesh;
  for (int i = kQuads - 1; i >= 0; --i) {
    const float z = -(0.5f + static_cast<float>(i) / 16.0f);
    const auto base = static_cast<uint32_t>(mesh.positions.size());
    mesh.positions.insert(mesh.positions.end(),
                          {{-1.6f, -0.9f, z}, {1.6f, -0.9f, z}, {1.6f, 0.9f, z}, {-1.6f, 0.9f, z}});
    mesh.uvs.insert(mesh.uvs.end(), {{0.0f, 0.0f}, {1.0f, 0.0f}, {1.0f, 1.0f}, {0.0f, 1.0f}});
    mesh.normals.insert(mesh.normals.end(), 4, glm::vec3(0.0f, 0.0f, 1.0f));
    mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  mesh.triangle_material.assign(mesh.triangle_count(), 0);
  model.materials.push_back(checker_material());
  model.update_bounds();
  return model;
}

}  // namespace tr
