#include "scene/mesh.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace tr {

namespace {

struct PositionKey {
  uint32_t x, y, z;
  bool operator==(const PositionKey&) const = default;
};

struct PositionKeyHash {
  std::size_t operator()(const PositionKey& k) const {
    uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
    h ^= (h >> 29) + k.y * 0xBF58476D1CE4E5B9ull;
    h ^= (h >> 31) + k.z * 0x94D049BB133111EBull;
    return static_cast<std::size_t>(h ^ (h >> 32));
  }
};

// Adding +0.0f turns -0.0 into +0.0, so that the two zeros (equal positions) share a key.
PositionKey key_of(const glm::vec3& p) {
  return {std::bit_cast<uint32_t>(p.x + 0.0f), std::bit_cast<uint32_t>(p.y + 0.0f),
          std::bit_cast<uint32_t>(p.z + 0.0f)};
}

}  // namespace

void compute_vertex_normals(Mesh& mesh, const std::vector<bool>* only) {
  const std::size_t n = mesh.positions.size();
  // Group vertices by exact position, so that UV or material seams do not show as shading seams.
  std::vector<uint32_t> group(n);
  std::unordered_map<PositionKey, uint32_t, PositionKeyHash> groups;
  groups.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto [it, inserted] = groups.try_emplace(key_of(mesh.positions[i]), static_cast<uint32_t>(groups.size()));
    group[i] = it->second;
  }

  // Double sums: a vertex of a large fan adds thousands of small vectors.
  std::vector<glm::dvec3> sum(groups.size(), glm::dvec3(0.0));
  const std::size_t tris = mesh.triangle_count();
  for (std::size_t t = 0; t < tris; ++t) {
    const uint32_t i0 = mesh.indices[3 * t], i1 = mesh.indices[3 * t + 1], i2 = mesh.indices[3 * t + 2];
    if (i0 >= n || i1 >= n || i2 >= n) continue;  // (the renderer drops such a triangle as invalid)
    const glm::dvec3 p0(mesh.positions[i0]), p1(mesh.positions[i1]), p2(mesh.positions[i2]);
    const glm::dvec3 c = glm::cross(p1 - p0, p2 - p0);  // length = twice the area: area weighting
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z)) continue;
    sum[group[i0]] += c;
    sum[group[i1]] += c;
    sum[group[i2]] += c;
  }

  mesh.normals.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (only && (i >= only->size() || !(*only)[i])) continue;
    const glm::dvec3 s = sum[group[i]];
    const double len = std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z);
    mesh.normals[i] = (len > 0.0 && std::isfinite(len)) ? glm::vec3(s / len) : glm::vec3(0.0f, 1.0f, 0.0f);
  }
}

}  // namespace tr
