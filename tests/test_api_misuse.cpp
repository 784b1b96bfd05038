// The library's API given what a hand-built scene can hold and load_obj would never make: indices
// past the vertices, an instance without a model, a model without materials, a texture without
// texels, a moved-from framebuffer; and the renderer's configuration checked the same way wherever
// it is given. Each is dropped and counted, or refused with std::invalid_argument, never read or
// written out of bounds.
#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "test_util.h"

namespace tr {
namespace {

// A grid of n x n quads over the view of canonical_camera, facing it.
Model grid_model(int n) {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) positions.emplace_back(-1.0f + 2.0f * x / n, -1.0f + 2.0f * y / n, 0.0f);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = static_cast<uint32_t>(y * (n + 1) + x), b = a + 1, c = a + static_cast<uint32_t>(n + 1), d = c + 1;
      indices.insert(indices.end(), {a, b, d, a, d, c});
    }
  return test::make_model(positions, indices);
}

Scene scene_of(const Model& m, int w, int h) {
  Scene s;
  s.camera = canonical_camera(w, h, Projection::Perspective);
  s.instances.push_back(ModelInstance{&m, {}, {}});
  return s;
}

// Triangles with an index past the vertices (just past, far past, the largest) are dropped and
// counted as invalid on every backend, banded (two threads) or not: the frame equals that of the
// mesh without them. (They had been read past the end of the vertex buffer, or crashed.)
TEST(HandBuilt, IndicesPastTheVerticesAreDroppedAsInvalid) {
  const Model clean = grid_model(20);
  Model bad = clean, without = clean;
  without.mesh.indices.clear();
  without.mesh.triangle_material.clear();
  const uint32_t n = static_cast<uint32_t>(clean.mesh.positions.size());
  const uint32_t past[] = {n, n + 5, 1u << 31, ~0u};
  int corrupted = 0;
  for (std::size_t t = 0; t < clean.mesh.triangle_count(); ++t) {
    if (t % 37 == 5) {
      bad.mesh.indices[3 * t + t % 3] = past[corrupted++ % 4];
    } else {
      without.mesh.indices.insert(without.mesh.indices.end(), &clean.mesh.indices[3 * t], &clean.mesh.indices[3 * t + 3]);
      without.mesh.triangle_material.push_back(0);
    }
  }
  ASSERT_GT(corrupted, 16);
  for (const Backend b : {Backend::Scalar, Backend::Sse41, Backend::Avx2, Backend::Avx512}) {
    if (!backend_supported(b)) continue;
    for (const int threads : {1, 2}) {
      Renderer r({b, threads, 0});
      Framebuffer want(96, 64), got(96, 64);
      FrameStats ws, gs;
      r.render(scene_of(without, 96, 64), RenderSettings{}, want, &ws);
      r.render(scene_of(bad, 96, 64), RenderSettings{}, got, &gs);
      const std::string what = std::string(backend_name(b)) + " x" + std::to_string(threads);
      std::string where;
      EXPECT_TRUE(test::same_buffers(got, want, &where)) << what << ": " << where;
      EXPECT_EQ(gs.dropped_invalid, ws.dropped_invalid + static_cast<uint64_t>(corrupted)) << what;
      EXPECT_EQ(gs.drawn, ws.drawn) << what;
      EXPECT_GT(gs.drawn, 0u) << what;
    }
  }
}

}  // namespace
}  // namespace tr
