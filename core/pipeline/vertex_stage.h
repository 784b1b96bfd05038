#pragma once
// The vertex stage: each vertex of an instance transformed once per frame to clip space, with its
// outcode, its snapped screen position (when no clipping can move it) and its varyings.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "clip.h"
#include "draw_state.h"
#include "setup.h"
#include "../scene/mesh.h"

namespace tr {

// Which varyings an instance's vertices carry, as offsets into its per-vertex float array.
struct VaryingLayout {
  int8_t uv = -1, normal = -1, light = -1, world = -1;
  int8_t count = 0;
  bool world_positions = false;  // keep world positions (flat shading's face normals)
};

struct InstanceTransform {
  glm::mat4 mvp{1.0f}, model{1.0f};
  glm::mat3 normal{1.0f};  // inverse transpose of the model matrix's upper 3x3
};

inline constexpr uint32_t kVertexInvalid = 1u << 15;  // NaN or infinite clip coordinates

// Clip-space positions are not kept: only triangles that need clipping use them, and those
// recompute them (clip_position, the same arithmetic), which saves 16 bytes of traffic per vertex.
//
// outcode and screen have one entry more, at size(): an invalid vertex (kVertexInvalid), which the
// AVX-512 early tests read in place of an index past the mesh's vertices (a mesh built by hand may
// hold one; load_obj refuses them; the scalar tests compare the indices with size() instead), so
// that such a triangle is dropped as invalid, not read out of bounds.
struct VertexBuffer {
  std::vector<uint32_t> outcode;
  std::vector<ProjectedVertex> screen;  // valid where (outcode & (kOutClip | kVertexInvalid)) == 0
  std::vector<glm::vec3> world;         // when layout.world_positions
  std::vector<float> var;               // layout.count per vertex
  int var_count = 0;

  void resize(std::size_t vertices, const VaryingLayout& layout);  // keeps capacity
  std::size_t size() const { return outcode.empty() ? 0 : outcode.size() - 1; }
  const float* varyings(std::size_t v) const { return var.data() + v * var_count; }
};

struct VertexStageParams;

// Wider versions of the stage's SSE2 loops for CPUs that have them (simd/vertex_avx2.cpp), chosen
// with the raster backend (backend_vertex_kernels). Each does the first vertices of [begin, end)
// with the same bits as the SSE2 loop and returns the first it left; null: the SSE2 loops only.
using VertexLoopFn = std::size_t (*)(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out);
struct VertexKernels {
  VertexLoopFn positions = nullptr;  // outcodes and screen positions
  VertexLoopFn normals = nullptr;    // normals through the normal matrix (Phong without point lights)
};

struct VertexStageParams {
  InstanceTransform xf;
  VaryingLayout layout;
  Viewport viewport;
  GuardBand guard;
  bool perspective = true;
  const DrawState* lighting = nullptr;  // Gouraud: lights for the per-vertex factor
  bool point_lights = false;
  VertexKernels wide;
};

inline glm::vec4 clip_position(const glm::mat4& mvp, const glm::vec3& p) { return mvp * glm::vec4(p, 1.0f); }

void run_vertex_stage(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out);

}  // namespace tr
