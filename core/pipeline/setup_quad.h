#pragma once
// Triangle setup four triangles at a time (simd/setup_quad.inl, built for the avx2 and for the
// avx512 backend: backend_setup_quad). For triangles that passed the primitive stage's early tests
// without clipping (so facing and area are settled), each lane gives exactly what setup_triangle
// gives that triangle: the same rotation, box and probe, and the plane solve's double operations
// in the same order per lane, so the same bits (the backend tests compare these backends'
// frames with the scalar backend's, whose setup is setup_triangle).
// One triangle at a time, setup is a long dependent sequence (rotation, box, a double division,
// the planes) of about 330 instructions; across four lanes most of it is shared.
#include <cstddef>
#include <cstdint>

#include "screen_triangle.h"
#include "setup.h"

namespace tr {

inline constexpr int kQuadLanes = 4;

struct SetupQuad {
  // The vertex indices of lane l's triangle, in its order, and its draw (every lane set; unused
  // lanes repeat a used one).
  alignas(16) uint32_t vertex[3][kQuadLanes];
  alignas(16) uint32_t draw[kQuadLanes];
};

// Where the quad's vertices are: projected positions, and var_count varyings per vertex (the
// vertex buffer's; vertex * var_count + var_count must stay below 2^31).
struct SetupQuadSource {
  const ProjectedVertex* screen = nullptr;
  const float* varyings = nullptr;
  int var_count = 0;
  bool perspective = true;
  Viewport viewport;
};

// Sets up the quad's triangles and writes those setup_triangle keeps (a pixel centre in the box,
// and one covered when the box has kProbedCentres or fewer) one after another at `out`, `bytes`
// apart (screen_triangle_bytes(var_count): room for four); returns which lanes it kept (bit l),
// lowest lane first at `out`.
using SetupQuadFn = unsigned (*)(const SetupQuadSource& src, const SetupQuad& q, std::byte* out, uint32_t bytes);

}  // namespace tr
