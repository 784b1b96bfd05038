#pragma once
// What a Renderer keeps from frame to frame (Renderer::Impl), shared by the files that run a frame:
//   renderer.cpp      the public API, the frame's preparation (instance cull, draw states, stage
//                     parameters), the choice between the two kinds of frame, lines and points
//   shared_frame.cpp  the shared pipeline: each stage over the whole frame, spread over the pool
//   banded_frame.cpp  banded frames: each worker draws its own rows of tiles start to finish
// Buffers live here and are reused frame to frame, so a steady-state frame does not allocate.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "../pipeline/band_rows.h"
#include "../pipeline/primitive_stage.h"
#include "../pipeline/tile_bins.h"
#include "../pipeline/tile_scratch.h"
#include "../pipeline/vertex_stage.h"
#include "../renderer.h"
#include "../util/worker_pool.h"

namespace tr {

using Clock = std::chrono::steady_clock;
inline double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// One instance of the scene as this frame draws it: whether it survived the instance cull, its
// stages' parameters, its materials' draw states, and its vertex stage's results.
struct InstanceWork {
  const ModelInstance* instance = nullptr;
  bool visible = false;
  VertexStageParams vertex;
  PrimitiveStageParams primitive;
  std::vector<uint16_t> draw_of_material;
  VertexBuffer vertices;
};

// A fixed run of one instance's triangles, the shared pipeline's unit of primitive work.
struct Chunk {
  int instance;
  std::size_t begin, end;
};

// One band of a banded frame: its own vertex results (per instance), bins and statistics.
struct Band {
  std::vector<VertexBuffer> vertices;
  ChunkBins bins;
  FrameStats stats;
  double start = 0, vertex_end = 0, primitive_end = 0, raster_end = 0;  // ms from the frame's start
  // What the cull pass of share b (the b-th slice of each instance's triangles) found to reach each
  // band: lists[instance * band_count + band] (cull_for_bands).
  std::vector<BandList> lists;
};

// Where a frame's tiles are drawn, read once per frame from the framebuffer.
struct FrameTarget {
  RasterTarget target;
  std::vector<uint8_t>& clean;  // per tile: already exactly the clear state (Framebuffer::clean_tiles)
  uint32_t clear_color;
};

// Whether a frame of `total_tris` triangles on `threads` threads is banded (banded_frame.cpp).
bool frame_is_banded(std::size_t total_tris, int threads);

struct Renderer::Impl {
  RendererConfig config;
  RasterTileFn raster = raster_tile_scalar;
  VertexKernels vertex_kernels;
  SetupQuadFn setup_quad = nullptr;
  BandCullFn band_cull = nullptr;
  WorkerPool pool{1};

  std::vector<InstanceWork> instances;
  std::vector<DrawState> draws;
  DrawState lighting;
  std::vector<Chunk> chunks;
  std::vector<ChunkBins> bins;
  // An unbanded frame's chunks and tiles are dealt with affinity (WorkerPool::for_each_owned).
  // Why: the primitive stage writes each chunk's set-up triangles into the chunk's arena, which the
  // raster's tiles read. Dealt freely, chunks and tiles went to either worker, so a worker's setup
  // wrote lines that the other core had read in the frame before; in the VM's slower phase (a
  // cache line 3-4x slower between the vCPUs) those writes made the primitive stage scale 1.6x
  // instead of 2x. With each worker keeping its share of the chunks and drawing the tiles whose
  // triangles it set up most of, interleaved in that phase: sphere-1m on two threads 9.16 -> 7.99
  // ms on avx512 (primitive stage 5.36 -> 4.57), 10.40 -> 9.21 on avx2; the 262,144-triangle
  // sphere 3.41 -> 2.84; quads-64 (one chunk) +0.6-1.9%; in the fast phase sphere-1m 8.14 against
  // 8.10. (The vertex stage dealt the same way gained nothing.)
  // The claims (room for the chunks and the tiles), the slot that set up each chunk, each slot's
  // bin entries per tile (slot-major), and the slot each tile is dealt to.
  WorkClaims claims;
  std::vector<int> chunk_slot, tile_owner;
  std::vector<uint32_t> slot_weight;
  std::vector<FrameStats> chunk_stats;
  std::vector<std::vector<LineSegment>> chunk_lines;
  std::vector<uint32_t> tile_order, tile_weight;
  std::vector<RasterCounters> tile_counters;
  std::vector<std::vector<BinRange>> thread_ranges;  // per pool slot: the tile being rastered's bins
  std::vector<TileScratch> tile_scratch;              // per pool slot: deferred shading's buffer
  std::vector<Band> bands;
  BandRows band_rows;  // which band draws each tile row
  // The most bin entries and arena bytes a band of a banded frame can need, whichever rows it is
  // dealt (see reserve_band_room); every band keeps room for that much.
  std::size_t banded_entries = 0, banded_arena = 0;
  // Per share of a banded frame's cull pass: the number of the last banded frame whose cull of that
  // share is done (frames are numbered from 1, so nothing needs clearing between frames).
  std::unique_ptr<std::atomic<uint64_t>[]> share_culled;
  std::size_t share_capacity = 0;
  uint64_t banded_frames = 0;

  int thread_count() const;

  // One TileScratch per pool slot, every one allocated before the tile pass (which slots a frame
  // uses is up to the scheduler, and a steady-state frame must not allocate).
  void ensure_tile_scratch() {
    if (tile_scratch.size() < static_cast<std::size_t>(thread_count())) tile_scratch.resize(static_cast<std::size_t>(thread_count()));
    for (TileScratch& s : tile_scratch) s.get();
  }

  template <class F>
  void run(bool parallel, F&& f) {
    if (parallel) pool.run(f);
    else f();
  }

  // Draws tile t from its bin ranges (the chunks' or the band's, in submission order) on pool slot
  // `slot`, clear included; keeps its counters in tile_counters[t] and returns them.
  RasterCounters draw_tile(const FrameTarget& ft, const TileGrid& grid, int t, const BinRange* ranges, int range_count,
                           int slot);

  int tile_size(int width, int height) const;
  void prepare(const Scene& scene, const RenderSettings& settings, const Framebuffer& fb, FrameStats& stats);
  void render(const Scene& scene, const RenderSettings& settings, Framebuffer& fb, FrameStats& stats);

  // The shared pipeline (shared_frame.cpp): stages over the whole frame, each spread over the pool.
  void render_shared(const Scene& scene, const TileGrid& grid, Framebuffer& fb, bool parallel, std::size_t total_tris,
                     FrameStats& stats);
  void make_chunks(std::size_t total_tris, int tiles);
  void shared_vertex_stage(bool parallel);
  void shared_primitive_stage(bool parallel, int tiles);
  void order_tiles(bool parallel, int tiles);
  void shared_raster_stage(const FrameTarget& ft, const TileGrid& grid, bool parallel);

  // Banded frames (banded_frame.cpp): each worker draws its own rows start to finish.
  void render_banded(const Scene& scene, const TileGrid& grid, Framebuffer& fb, int band_count, std::size_t total_tris,
                     StageTimes& times);
  void make_band_room(int band_count);
  PrimitiveStageParams band_params(Band& band, std::size_t instance, int b, int band_count) const;
  void band_vertex_stage(Band& band);
  void cull_shares(Band& band, int b, int band_count, std::atomic<std::size_t>& next_share, uint64_t frame_number);
  void wait_for_share(std::size_t share, uint64_t frame_number) const;
  void band_primitive_stage(Band& band, int b, int band_count, int tiles, uint64_t frame_number);
  void band_raster_stage(const FrameTarget& ft, const TileGrid& grid, Band& band, int b, int slot);
  void reserve_band_room(int band_count);
};

}  // namespace tr
