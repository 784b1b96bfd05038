#pragma once
// The primitive stage: per triangle, reject, clip, project, cull, set up and bin.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "band_cull.h"
#include "frame_stats.h"
#include "setup_quad.h"
#include "tile_bins.h"
#include "vertex_stage.h"
#include "../scene/mesh.h"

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
  bool mirrored = false;                 // the instance's transform reverses winding: face normals negated
  bool point_lights = false;
  bool wireframe = false;                // emit edges of visible triangles instead of binning them
  // When set, unclipped triangles are set up four at a time by it (setup_quad.h; the same
  // triangles as setup_triangle), except under flat shading and in wireframe.
  SetupQuadFn setup_quad = nullptr;
  const TileGrid* grid = nullptr;
  // A banded frame (frame/banded_frame.cpp) first runs cull_for_bands over slices of the triangles, which
  // lists for every band the triangles that can reach its tile rows; then, per band, this stage
  // over those lists (`listed`), binning only to the band's rows. Each triangle is counted in
  // exactly one band, so the bands' statistics add up to those of an unbanded frame.
  TileBand band;
  // When set, the stage runs over the entries listed[tri_begin, tri_end) of cull_for_bands
  // (triangle index | flags) instead of the triangles [tri_begin, tri_end), without repeating
  // the tests cull_for_bands made.
  const uint32_t* listed = nullptr;
  // When set, cull_for_bands takes whole groups of 16 triangles through it (band_cull.h), and so
  // do the early tests of the stage over triangles (not `listed`) where it sets up four at a time.
  BandCullFn band_cull = nullptr;
};

// Bytes each ScreenTriangle of these draws takes in an arena (its varyings, and the face lighting
// of flat shading).
inline uint32_t arena_triangle_bytes(const PrimitiveStageParams& p) {
  return screen_triangle_bytes(p.layout.count + (p.flat_lighting ? 1 : 0));
}

inline constexpr uint32_t kListedCounted = 1u << 31;  // this band counts the triangle's outcome
inline constexpr uint32_t kListedClip = 1u << 30;     // the triangle is to be clipped
inline constexpr uint32_t kListedIndex = kListedClip - 1;

// One band's list from cull_for_bands: entries (triangle index | kListed flags) in triangle order.
// Its room is made before a pass appends to it, for every triangle of the pass and a band_cull
// group's 16 lanes past them, so the pass appends without checks, and the kernel writes a group's
// whole register straight to the end. (Appending each group from a buffer with
// std::vector::insert, a memmove call per group and band: Scene/bunny-1080p/avx512/threads:2 1.26 ms
// against 1.20, Stage/cull_bands/bunny/avx512 0.198 against 0.186.)
class BandList {
 public:
  // Room for `entries` entries and a group past them; keeps the entries (allocates only to grow).
  void make_room(std::size_t entries) {
    if (room_.size() < entries + kBandCullLanes) room_.resize(entries + kBandCullLanes);
  }
  void clear() { size_ = 0; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const uint32_t* data() const { return room_.data(); }
  std::span<const uint32_t> entries() const { return {room_.data(), size_}; }
  uint32_t back() const { return room_[size_ - 1]; }
  void push_back(uint32_t entry) { room_[size_++] = entry; }  // within the room made
  uint32_t* end() { return room_.data() + size_; }            // where a group's lanes go
  void grew(std::size_t n) { size_ += n; }                     // by n of them

 private:
  std::vector<uint32_t> room_;
  std::size_t size_ = 0;
};

// The cull pass of a banded frame over triangles [tri_begin, tri_end) (fewer than 2^30): appends
// each triangle that goes on to setup to lists[b] of every band b of p.band.count whose tile rows
// its pixel rows reach, flagged kListedCounted for the band of its first row, and each triangle to
// be clipped to every list, flagged kListedClip (band 0 counts it). Counts in `stats` the outcomes it decides:
// submitted, invalid, outside, degenerate and back-facing triangles. Makes the lists' room first,
// which allocates only where it was not made beforehand.
void cull_for_bands(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, BandList* lists,
                    FrameStats& stats);

struct PrimitiveOutput {
  ChunkBins* bins = nullptr;
  std::vector<LineSegment>* lines = nullptr;
  FrameStats* stats = nullptr;
};

void run_primitive_stage(const PrimitiveStageParams& p, std::size_t tri_begin, std::size_t tri_end, PrimitiveOutput& out);

}  // namespace tr
