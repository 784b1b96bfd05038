#pragma once
#include <cstdint>

namespace tr {

// Where a frame's time went: wall-clock milliseconds of each stage (renderer.cpp, frame/). In the
// shared pipeline the stages follow one another (each ends when its last worker does). In a banded
// frame every worker runs them all for its own rows; the times are those of the band that ended last,
// the frame's critical path (its primitive stage includes the wait for the other workers' shares of
// the cull pass), and band_start is how long after the frame's start that band began (a worker
// waking up, or one that drew another band first: on a loaded machine this had been counted as
// the vertex stage). They add up to a little less than the frame (the hand-offs between stages).
struct StageTimes {
  double prepare = 0;    // instance culling, draw states, buffers
  double band_start = 0; // banded frames: until the band that ended last began (0 otherwise)
  double vertex = 0;     // transform, outcodes, projection and snapping of every vertex
  double primitive = 0;  // early tests, clipping, setup, binning and sorting the bins
  double raster = 0;     // the tiles: clear, coverage, depth, shading
  double lines = 0;      // wireframe edges and points
};

// What happened to the triangles of one frame. Every submitted triangle lands in exactly one of
// culled_instance, culled_backface, culled_outside, dropped_invalid, dropped_degenerate,
// dropped_empty or drawn (a clipped triangle counts in `clipped` as well, and its pieces may be
// dropped as degenerate or empty; it counts as drawn when at least one piece is binned).
struct FrameStats {
  uint64_t triangles_submitted = 0;
  uint64_t culled_instance = 0;     // in instances whose bounding sphere is outside the frustum
  uint64_t culled_backface = 0;
  uint64_t culled_outside = 0;      // entirely outside one frustum plane
  uint64_t clipped = 0;             // crossed the near/far plane or the guard band and were clipped
  uint64_t dropped_invalid = 0;     // NaN or infinite coordinates
  uint64_t dropped_degenerate = 0;  // zero area after snapping
  uint64_t dropped_empty = 0;       // box without a pixel centre (or outside the frame), or a box of
                                    // at most 4 centres none of which is covered (setup.cpp)
  uint64_t drawn = 0;               // reached the raster stage
  uint64_t screen_triangles = 0;    // ScreenTriangles set up (clipping may make several of one)
  uint64_t bin_entries = 0;         // tile references written
  uint64_t full_tile_entries = 0;   // of which whole covered tiles
  uint64_t pixels_covered = 0;      // centres covered (before the depth test)
  uint64_t pixels_shaded = 0;       // fragments written
  uint64_t lines_drawn = 0;
  StageTimes stages;
  // How the frame ran: on how many threads (a frame too small to share runs on the calling thread
  // alone, whatever the renderer's count), and whether banded (each worker its own tile rows, every
  // stage) or shared (each stage over all workers), see frame/frame_state.h.
  int threads = 1;
  bool banded = false;

  void add_geometry(const FrameStats& o) {
    triangles_submitted += o.triangles_submitted;
    culled_instance += o.culled_instance;
    culled_backface += o.culled_backface;
    culled_outside += o.culled_outside;
    clipped += o.clipped;
    dropped_invalid += o.dropped_invalid;
    dropped_degenerate += o.dropped_degenerate;
    dropped_empty += o.dropped_empty;
    drawn += o.drawn;
    screen_triangles += o.screen_triangles;
    bin_entries += o.bin_entries;
    full_tile_entries += o.full_tile_entries;
    lines_drawn += o.lines_drawn;
  }
};

}  // namespace tr
