#include "pipeline/vertex_stage.h"


#include "pipeline/shade_scalar.h"

namespace tr {

void VertexBuffer::resize(std::size_t vertices, const VaryingLayout& layout) {
  outcode.resize(vertices);
  screen.resize(vertices);
  world.resize(layout.world_positions ? vertices : 0);
  var_count = layout.count;
  var.resize(vertices * static_cast<std::size_t>(layout.count));
}

void run_vertex_stage(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const VaryingLayout& L = p.layout;

  // Positions: clip space, outcode, snapped screen position. Written out rather than through
  // glm::mat4 * vec4 so the loop stays tight; the arithmetic is GLM's, term for term
  // ((m0 x + m1 y) + (m2 z + m3 w), with w = 1), so the results are the same bits.
  const glm::mat4& m = p.xf.mvp;
  const float m00 = m[0][0], m01 = m[0][1], m02 = m[0][2], m03 = m[0][3];
  const float m10 = m[1][0], m11 = m[1][1], m12 = m[1][2], m13 = m[1][3];
  const float m20 = m[2][0], m21 = m[2][1], m22 = m[2][2], m23 = m[2][3];
  const float m30 = m[3][0], m31 = m[3][1], m32 = m[3][2], m33 = m[3][3];
  const glm::vec3* pos = mesh.positions.data();
  for (std::size_t v = begin; v < end; ++v) {
    const float x = pos[v].x, y = pos[v].y, z = pos[v].z;
    const glm::vec4 clip((m00 * x + m10 * y) + (m20 * z + m30), (m01 * x + m11 * y) + (m21 * z + m31),
                         (m02 * x + m12 * y) + (m22 * z + m32), (m03 * x + m13 * y) + (m23 * z + m33));
    // Any NaN or infinity makes this sum NaN, which compares unequal to 0.
    const bool finite = clip.x * 0.0f + clip.y * 0.0f + clip.z * 0.0f + clip.w * 0.0f == 0.0f;
    uint32_t code = kVertexInvalid;
    if (finite) {
      code = outcode(clip, p.guard);
      if ((code & kOutClip) == 0) {
        out.screen[v] = project_vertex(clip, p.viewport, p.perspective);
        if (!projection_in_range(out.screen[v])) code = kVertexInvalid;
      }
    }
    out.outcode[v] = code;
  }

  // Varyings, each kind in its own loop.
  const std::size_t stride = static_cast<std::size_t>(out.var_count);
  float* var = out.var.data();
  if (L.uv >= 0) {
    for (std::size_t v = begin; v < end; ++v) {
      var[v * stride + L.uv] = mesh.uvs[v].x;
      var[v * stride + L.uv + 1] = mesh.uvs[v].y;
    }
  }
  const bool need_world = L.world_positions || L.world >= 0 || (L.light >= 0 && p.point_lights);
  if (!need_world && L.normal < 0 && L.light < 0) return;
  for (std::size_t v = begin; v < end; ++v) {
    glm::vec3 world(0.0f), normal(0.0f);
    if (need_world) world = glm::vec3(p.xf.model * glm::vec4(mesh.positions[v], 1.0f));
    if (L.world_positions) out.world[v] = world;
    if (L.normal >= 0 || L.light >= 0) normal = p.xf.normal * mesh.normals[v];
    float* vv = var + v * stride;
    if (L.normal >= 0) {
      vv[L.normal] = normal.x;
      vv[L.normal + 1] = normal.y;
      vv[L.normal + 2] = normal.z;
    }
    if (L.light >= 0) {  // Gouraud: the lighting factor per vertex, interpolated across the face
      const float n[3] = {normal.x, normal.y, normal.z}, w[3] = {world.x, world.y, world.z};
      ref::light_factor(*p.lighting, n, w, p.point_lights, vv + L.light);
    }
    if (L.world >= 0) {
      vv[L.world] = world.x;
      vv[L.world + 1] = world.y;
      vv[L.world + 2] = world.z;
    }
  }
}

}  // namespace tr
