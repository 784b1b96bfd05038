#include "pipeline/vertex_stage.h"

#include <cmath>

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
  const bool need_world = L.world_positions || L.world >= 0 || (L.light >= 0 && p.point_lights);
  for (std::size_t v = begin; v < end; ++v) {
    const glm::vec4 pos(mesh.positions[v], 1.0f);
    const glm::vec4 clip = clip_position(p.xf.mvp, mesh.positions[v]);
    uint32_t code;
    if (!(std::isfinite(clip.x) && std::isfinite(clip.y) && std::isfinite(clip.z) && std::isfinite(clip.w))) {
      code = kVertexInvalid;
    } else {
      code = outcode(clip, p.guard);
      if ((code & kOutClip) == 0) out.screen[v] = project_vertex(clip, p.viewport, p.perspective);
    }
    out.outcode[v] = code;

    glm::vec3 world(0.0f), normal(0.0f);
    if (need_world) world = glm::vec3(p.xf.model * pos);
    if (L.world_positions) out.world[v] = world;
    if (L.normal >= 0 || L.light >= 0) normal = p.xf.normal * mesh.normals[v];
    float* var = out.var.data() + v * static_cast<std::size_t>(out.var_count);
    if (L.uv >= 0) {
      var[L.uv] = mesh.uvs[v].x;
      var[L.uv + 1] = mesh.uvs[v].y;
    }
    if (L.normal >= 0) {
      var[L.normal] = normal.x;
      var[L.normal + 1] = normal.y;
      var[L.normal + 2] = normal.z;
    }
    if (L.light >= 0) {  // Gouraud: the lighting factor per vertex, interpolated across the face
      const float n[3] = {normal.x, normal.y, normal.z}, w[3] = {world.x, world.y, world.z};
      ref::light_factor(*p.lighting, n, w, p.point_lights, var + L.light);
    }
    if (L.world >= 0) {
      var[L.world] = world.x;
      var[L.world + 1] = world.y;
      var[L.world + 2] = world.z;
    }
  }
}

}  // namespace tr
