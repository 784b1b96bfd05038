#pragma once
// Shared geometry. OBJ corners (position, normal, uv indices) are merged into unique vertices at
// load time so that the vertex stage transforms each vertex exactly once per frame.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace tr {

struct Mesh {
  std::vector<glm::vec3> positions;       // per vertex
  std::vector<glm::vec3> normals;         // per vertex, unit length (computed where the file has none)
  std::vector<glm::vec2> uvs;             // per vertex; (0, 0) where the file has none
  std::vector<uint32_t> indices;          // three per triangle, counter-clockwise = front
  std::vector<uint16_t> triangle_material;  // per triangle, index into Model::materials

  std::size_t vertex_count() const { return positions.size(); }
  std::size_t triangle_count() const { return indices.size() / 3; }
};

// Area-weighted vertex normals: each triangle adds its (unnormalized) cross product to its three
// vertices' positions; vertices that share a position share the sum. Degenerate sums get +Y.
// With `only`, just the vertices it marks get them (the others, and those past its end, keep their
// normals). Triangles with an index past the vertices add nothing.
void compute_vertex_normals(Mesh& mesh, const std::vector<bool>* only = nullptr);

}  // namespace tr
