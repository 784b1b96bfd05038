#pragma once
// The primitive stage: per triangle, reject, clip, project, cull, set up and bin.
#include <cstdint>
#include <vector>

#include "pipeline/frame_stats.h"
#include "pipeline/tile_bins.h"
#include "pipeline/vertex_stage.h"
#include "scene/mesh.h"

namespace tr {

// A line in 24.8 fixed point (wireframe edges), drawn after the triangle pass.
struct LineSegment {
  int32_t x0, y0, x1, y1;
};

struct PrimitiveStageParams {
  const Mesh* mesh = nullptr;
  const VertexBuffer* vertices = nullptr;
  glm::mat4 mvp{1.0f};                   // to recompute clip positions for triangles being clipped
  VaryingLayout layout;
  SetupParams setup;                     // viewport, cull, perspective, varying_count
  GuardBand guard;
  const uint16_t* draw_of_material = nullptr;  // DrawState index per material of the mesh
  uint16_t material_count = 0;
  const DrawState* flat_lighting = nullptr;    // set for flat shading: face lighting at setup
  bool point_lights = false;
  bool wireframe = false;                // emit edges of visible triangles instead of binning them
  const TileGrid* grid = nullptr;
  // A banded frame (renderer.cpp) runs this stage once per band over every triangle. This pass
  // sets up only the triangles that reach the band's tile rows and bins them only there; each
  // triangle is counted in exactly one band (see TileBand), so the bands' statistics add up to
  // those of an unbanded frame.
  TileBand band;
};

struct PrimitiveOutput {
  ChunkBins* bins = nullptr;
  std::vector<LineSegment>* lines = nullptr;
  FrameStats* stats = nullptr;
};

void run_primitive_stage(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, PrimitiveOutput& out);

}  // namespace tr
