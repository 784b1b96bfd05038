// The shared pipeline (renderer.cpp's stages 2-4): each stage runs over the whole frame, spread
// over the pool, and the next begins when it is done.
//   2 vertex stage    parallel over blocks of vertices (each vertex once)
//   3 primitive stage parallel over fixed chunks of triangles; each chunk bins into its own lists
//   4 raster stage    parallel over tiles, heaviest first; a tile replays chunk 0, 1, ... in order
// 3 and 4 deal their work with affinity (WorkerPool::for_each_owned; why: frame_state.h).
#include <algorithm>
#include <numeric>

#include "frame/frame_state.h"

namespace tr {
namespace {

constexpr std::size_t kVertexBlock = 8192;

}  // namespace

void Renderer::Impl::render_shared(const Scene& scene, const TileGrid& grid, Framebuffer& fb, bool parallel,
                                   std::size_t total_tris, FrameStats& stats) {
  const int tiles = grid.count();
  make_chunks(total_tris, tiles);
  const FrameTarget ft{{fb.renderer_color(), fb.renderer_depth(), fb.renderer_overdraw(), fb.stride()},
                       fb.clean_tiles(grid.tile_size, tiles, scene.clear_color),
                       scene.clear_color};
  Clock::time_point stage_end[4];
  stage_end[0] = Clock::now();
  run(parallel, [&] {
    shared_vertex_stage(parallel);
    stage_end[1] = Clock::now();
    shared_primitive_stage(parallel, tiles);
    stage_end[2] = Clock::now();
    order_tiles(parallel, tiles);
    shared_raster_stage(ft, grid, parallel);
  });
  stage_end[3] = Clock::now();
  stats.stages.vertex = ms_between(stage_end[0], stage_end[1]);
  stats.stages.primitive = ms_between(stage_end[1], stage_end[2]);
  stats.stages.raster = ms_between(stage_end[2], stage_end[3]);
  for (const FrameStats& s : chunk_stats) stats.add_geometry(s);
}

// The frame's chunks, and room for everything the stages write per chunk, tile and pool slot,
// made before the workers start (the tile pass never allocates).
void Renderer::Impl::make_chunks(std::size_t total_tris, int tiles) {
  const int threads = thread_count();
  // Fixed chunks of triangles. Their size only affects balance, never the image.
  const std::size_t chunk_tris = std::clamp<std::size_t>(total_tris / (static_cast<std::size_t>(threads) * 16), 1024, 16384);
  chunks.clear();
  for (std::size_t i = 0; i < instances.size(); ++i) {
    if (!instances[i].visible) continue;
    const std::size_t n = instances[i].instance->model->mesh.triangle_count();
    for (std::size_t b = 0; b < n; b += chunk_tris) chunks.push_back({static_cast<int>(i), b, std::min(n, b + chunk_tris)});
  }
  if (bins.size() < chunks.size()) bins.resize(chunks.size());
  chunk_stats.assign(chunks.size(), FrameStats{});
  if (chunk_lines.size() < chunks.size()) chunk_lines.resize(chunks.size());
  thread_ranges.resize(static_cast<std::size_t>(threads));
  for (std::vector<BinRange>& r : thread_ranges) r.reserve(chunks.size());
  ensure_tile_scratch();
  claims.reserve(std::max(chunks.size(), static_cast<std::size_t>(tiles)));
  chunk_slot.assign(chunks.size(), 0);
  tile_owner.resize(static_cast<std::size_t>(tiles));
  slot_weight.resize(static_cast<std::size_t>(threads) * static_cast<std::size_t>(tiles));
}

// 2: every visible instance's vertices, in blocks over the pool.
void Renderer::Impl::shared_vertex_stage(bool parallel) {
  for (InstanceWork& w : instances) {
    if (!w.visible) continue;
    const Mesh& mesh = w.instance->model->mesh;
    const std::size_t n = mesh.vertex_count();
    if (parallel && n > kVertexBlock) {  // (one block: no task to hand out)
      pool.for_each((n + kVertexBlock - 1) / kVertexBlock, [&](std::size_t b, int) {
        run_vertex_stage(mesh, w.vertex, b * kVertexBlock, std::min(n, (b + 1) * kVertexBlock), w.vertices);
      });
    } else {
      run_vertex_stage(mesh, w.vertex, 0, n, w.vertices);
    }
  }
}

// 3: cull, clip, set up and bin each chunk into its own bins.
void Renderer::Impl::shared_primitive_stage(bool parallel, int tiles) {
  auto do_chunk = [&](std::size_t c) {
    const Chunk& ch = chunks[c];
    bins[c].reset(tiles, ch.end - ch.begin);
    chunk_lines[c].clear();
    FrameStats local;  // (chunk_stats[c] shares cache lines with its neighbours, see draw_tile)
    PrimitiveOutput out{&bins[c], &chunk_lines[c], &local};
    run_primitive_stage(instances[ch.instance].primitive, ch.begin, ch.end, out);
    chunk_stats[c] = local;
    bins[c].finalize(tiles);
  };
  if (!parallel) {
    for (std::size_t c = 0; c < chunks.size(); ++c) do_chunk(c);
    return;
  }
  // Worker s's own chunks are the s-th of T contiguous shares: a share of a mesh's triangles
  // mostly covers its own part of the frame, so its tiles' triangles are mostly its own.
  const std::size_t n = chunks.size(), shares = static_cast<std::size_t>(thread_count());
  pool.for_each_owned(
      n, [](std::size_t k) { return k; }, [&](std::size_t c) { return static_cast<int>(c * shares / n); }, claims,
      [&](std::size_t c, int slot) {
        do_chunk(c);
        chunk_slot[c] = slot;
      });
}

// Before 4: each tile's bin entries (its weight), the tiles heaviest first so that a big tile is
// not left for last, and (on several threads) each tile's owner, the worker that set up most of
// its entries.
void Renderer::Impl::order_tiles(bool parallel, int tiles) {
  const int threads = thread_count();
  tile_weight.assign(tiles, 0);
  if (parallel) std::fill(slot_weight.begin(), slot_weight.end(), 0u);
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    uint32_t* by_slot = parallel ? &slot_weight[static_cast<std::size_t>(chunk_slot[c]) * static_cast<std::size_t>(tiles)] : nullptr;
    for (int t = 0; t < tiles; ++t) {
      const uint32_t entries = bins[c].count(t);
      tile_weight[t] += entries;
      if (by_slot) by_slot[t] += entries;
    }
  }
  if (parallel) {
    for (int t = 0; t < tiles; ++t) {
      int best = t % threads;  // (an empty tile: dealt in turn)
      for (int k = 0; k < threads; ++k)
        if (slot_weight[static_cast<std::size_t>(k) * tiles + t] > slot_weight[static_cast<std::size_t>(best) * tiles + t]) best = k;
      tile_owner[t] = best;
    }
  }
  tile_order.resize(tiles);
  std::iota(tile_order.begin(), tile_order.end(), 0u);
  // (std::sort with the index as tie-break: a strict total order, and no temporary buffer.)
  std::sort(tile_order.begin(), tile_order.end(), [&](uint32_t a, uint32_t b) {
    return tile_weight[a] != tile_weight[b] ? tile_weight[a] > tile_weight[b] : a < b;
  });
}

// 4: each tile replays the chunks' bins for it, chunk 0 first.
void Renderer::Impl::shared_raster_stage(const FrameTarget& ft, const TileGrid& grid, bool parallel) {
  tile_counters.assign(grid.count(), RasterCounters{});
  auto do_tile = [&](int t, int slot) {
    if (tile_weight[t] == 0 && ft.clean[t]) return;  // already exactly the clear state
    std::vector<BinRange>& ranges = thread_ranges[static_cast<std::size_t>(slot)];
    ranges.clear();
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      const BinRange r = bins[c].range(t);
      if (r.count) ranges.push_back(r);
    }
    draw_tile(ft, grid, t, ranges.data(), static_cast<int>(ranges.size()), slot);
  };
  if (parallel) {
    pool.for_each_owned(
        tile_order.size(), [&](std::size_t k) { return tile_order[k]; }, [&](std::size_t t) { return tile_owner[t]; },
        claims, [&](std::size_t t, int slot) { do_tile(static_cast<int>(t), slot); });
  } else {
    for (uint32_t t : tile_order) do_tile(static_cast<int>(t), 0);
  }
}

}  // namespace tr
