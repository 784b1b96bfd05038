// Banded frames: the tile rows are dealt out to the workers (in turn, then by how the frame before
// went: BandRows) and each worker draws its band start to finish: every vertex (into its own
// buffer), then setup and binning of the triangles that reach its rows, then its tiles. Only the
// culling is shared: the triangles are cut into n slices (shares), each culled once, by whichever
// worker takes it, into a list per band of the triangles that reach that band's rows
// (cull_for_bands); a band sets up the triangles of its lists, share by share. So the vertex stage
// is repeated in every band, but apart from those short lists nothing one worker writes is read by
// another; in the shared pipeline, moving vertices and set-up triangles between the cores' caches
// cost more than the stages themselves (the primitive stage took as long on two threads as on one).
// Each tile sees the same triangles in the same order as in the shared pipeline, so the bytes do
// not depend on the path.
#include <algorithm>
#include <thread>

#include "frame/frame_state.h"

namespace tr {
namespace {

// Measured on 2 threads (Scene/ benchmark, avx512): banded against shared, spot-console 0.237 ->
// 0.183 ms, bunny-1080p 3.46 -> 2.80, spot-1080p 0.99 -> 0.87 (when every band still culled every
// triangle); culling shared against culling in every band, bunny-1080p 2.57 -> 2.34, spot-console
// 0.165 -> 0.162, spot-1080p 0.76 -> 0.75 (6 interleaved rounds). The repeated vertex stage is why
// banding is bounded: the 262k-triangle sphere draws in 5.58 ms banded and 5.66 shared, sphere-1m in
// 14.2 banded and 13.4 shared (4 interleaved rounds). Triangles x threads up to this:
constexpr std::size_t kBandedMaxTriangleWork = 1u << 18;  // 262,144: 131k triangles on 2 threads

}  // namespace

bool frame_is_banded(std::size_t total_tris, int threads) {
  return total_tris * static_cast<std::size_t>(threads) <= kBandedMaxTriangleWork;
}

void Renderer::Impl::render_banded(const Scene& scene, const TileGrid& grid, Framebuffer& fb, int band_count,
                                   std::size_t total_tris, StageTimes& times) {
  const int tiles = grid.count();
  tile_counters.assign(tiles, RasterCounters{});
  const FrameTarget ft{{fb.renderer_color(), fb.renderer_depth(), fb.renderer_overdraw(), fb.stride()},
                       fb.clean_tiles(grid.tile_size, tiles, scene.clear_color),
                       scene.clear_color};
  ensure_tile_scratch();
  make_band_room(band_count);
  band_rows.deal(grid.tiles_y, band_count);
  const std::size_t n = static_cast<std::size_t>(band_count);
  const uint64_t frame_number = ++banded_frames;
  std::atomic<std::size_t> next_share{0};
  const Clock::time_point frame_start = Clock::now();
  pool.run([&] {
    pool.for_each(n, [&](std::size_t bi, int slot) {
      const int b = static_cast<int>(bi);
      Band& band = bands[bi];
      band.start = ms_between(frame_start, Clock::now());
      band.bins.reset(tiles, total_tris / n + 1);
      band.stats = FrameStats{};
      band_vertex_stage(band);
      band.vertex_end = ms_between(frame_start, Clock::now());
      cull_shares(band, b, band_count, next_share, frame_number);
      wait_for_share(0, frame_number);
      const Clock::time_point rows_start = Clock::now();
      band_primitive_stage(band, b, band_count, tiles, frame_number);
      band.primitive_end = ms_between(frame_start, Clock::now());
      band_raster_stage(ft, grid, band, b, slot);
      const Clock::time_point rows_end = Clock::now();
      band.raster_end = ms_between(frame_start, rows_end);
      const std::chrono::duration<double> before = rows_start - frame_start, rows = rows_end - rows_start;
      band_rows.record_band(b, before.count(), rows.count());
    });
  });
  const Band* last = &bands[0];
  for (std::size_t b = 1; b < n; ++b)
    if (bands[b].raster_end > last->raster_end) last = &bands[b];
  times.band_start = last->start;
  times.vertex = last->vertex_end - last->start;
  times.primitive = last->primitive_end - last->vertex_end;
  times.raster = last->raster_end - last->primitive_end;
  reserve_band_room(band_count);
}

// The bands, their cull lists with room for every triangle of their share, and the shares' done
// marks, before the workers start: a share, once taken, must be finished (the other workers wait
// for it), so its pass may not throw.
void Renderer::Impl::make_band_room(int band_count) {
  const std::size_t n = static_cast<std::size_t>(band_count);
  if (bands.size() < n) bands.resize(n);
  for (std::size_t s = 0; s < n; ++s) {
    bands[s].lists.resize(instances.size() * n);
    bands[s].vertices.resize(instances.size());
    for (std::size_t i = 0; i < instances.size(); ++i) {
      const std::size_t tris = instances[i].visible ? instances[i].instance->model->mesh.triangle_count() : 0;
      for (std::size_t t = 0; t < n; ++t) bands[s].lists[i * n + t].make_room(tris * (s + 1) / n - tris * s / n);
    }
  }
  if (share_capacity < n) {
    share_culled = std::make_unique<std::atomic<uint64_t>[]>(n);
    for (std::size_t s = 0; s < n; ++s) share_culled[s].store(0);
    share_capacity = n;
  }
}

// Instance i's primitive stage as band b runs it: on the band's own vertices, for the band's rows.
PrimitiveStageParams Renderer::Impl::band_params(Band& band, std::size_t instance, int b, int band_count) const {
  PrimitiveStageParams pp = instances[instance].primitive;
  pp.vertices = &band.vertices[instance];
  pp.band = TileBand{b, band_count, band_rows.table()};
  return pp;
}

// Every visible instance's vertices, all of them, into the band's own buffers.
void Renderer::Impl::band_vertex_stage(Band& band) {
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const InstanceWork& w = instances[i];
    if (!w.visible) continue;
    const Mesh& mesh = w.instance->model->mesh;
    VertexBuffer& vb = band.vertices[i];
    vb.resize(mesh.vertex_count(), w.vertex.layout);
    run_vertex_stage(mesh, w.vertex, 0, mesh.vertex_count(), vb);
  }
}

// The cull pass, share by share, whoever is free taking the next (so no worker waits for one that
// has not started), on the taker's own vertices. (A worker takes shares only before it waits for
// any, and finishes each one it takes, so every share it waits for is finished. Waiting for them
// all first cost bunny-1080p on 2 threads a few percent: the worker ending its cull first idled
// until the other ended its own.)
void Renderer::Impl::cull_shares(Band& band, int b, int band_count, std::atomic<std::size_t>& next_share,
                                 uint64_t frame_number) {
  const std::size_t n = static_cast<std::size_t>(band_count);
  for (std::size_t s; (s = next_share.fetch_add(1)) < n;) {
    for (std::size_t i = 0; i < instances.size(); ++i) {
      BandList* lists = &bands[s].lists[i * n];
      for (std::size_t t = 0; t < n; ++t) lists[t].clear();
      if (!instances[i].visible) continue;
      const std::size_t tris = instances[i].instance->model->mesh.triangle_count();
      cull_for_bands(band_params(band, i, b, band_count), tris * s / n, tris * (s + 1) / n, lists, band.stats);
    }
    share_culled[s].store(frame_number, std::memory_order_release);
  }
}

void Renderer::Impl::wait_for_share(std::size_t share, uint64_t frame_number) const {
  while (share_culled[share].load(std::memory_order_acquire) != frame_number) std::this_thread::yield();
}

// Setup and binning of what each share listed for this band, in share order, which is submission
// order, each share's list as soon as its cull is done.
void Renderer::Impl::band_primitive_stage(Band& band, int b, int band_count, int tiles, uint64_t frame_number) {
  const std::size_t n = static_cast<std::size_t>(band_count);
  PrimitiveOutput out{&band.bins, nullptr, &band.stats};
  for (std::size_t i = 0; i < instances.size(); ++i) {
    if (!instances[i].visible) continue;
    PrimitiveStageParams pp = band_params(band, i, b, band_count);
    for (std::size_t s = 0; s < n; ++s) {
      wait_for_share(s, frame_number);
      const BandList& list = bands[s].lists[i * n + static_cast<std::size_t>(b)];
      pp.listed = list.data();
      run_primitive_stage(pp, 0, list.size(), out);
    }
  }
  band.bins.finalize(tiles);
}

// The band's rows of tiles, each row's work recorded for the next frame's deal.
void Renderer::Impl::band_raster_stage(const FrameTarget& ft, const TileGrid& grid, Band& band, int b, int slot) {
  const uint16_t* row_table = band_rows.table();
  for (int ty = 0; ty < grid.tiles_y; ++ty) {
    if (row_table[ty] != b) continue;
    uint64_t entries = 0, shaded = 0;
    int drawn = 0;
    for (int tx = 0; tx < grid.tiles_x; ++tx) {
      const int t = ty * grid.tiles_x + tx;
      const BinRange range = band.bins.range(t);
      if (range.count == 0 && ft.clean[t]) continue;  // already exactly the clear state
      shaded += draw_tile(ft, grid, t, &range, range.count ? 1 : 0, slot).pixels_shaded;
      entries += range.count;
      ++drawn;
    }
    band_rows.record(ty, entries, shaded, drawn);
  }
}

// What this frame would need of one band dealt every row: all its bin entries (each belongs to the
// band of its tile), and every triangle set up (each is counted by one band, the pieces of a
// clipped one by band 0), plus four, as setup is handed room for a triangle (four, SetupQuad)
// before it knows whether it keeps them. Neither depends on the deal, so frames already seen never
// grow a band.
void Renderer::Impl::reserve_band_room(int band_count) {
  std::size_t entries = 0, triangles = kQuadLanes;
  uint32_t bytes = 0;
  for (std::size_t b = 0; b < static_cast<std::size_t>(band_count); ++b) {
    entries += bands[b].bins.entry_count();
    triangles += bands[b].stats.screen_triangles;
  }
  for (const InstanceWork& w : instances) bytes = std::max(bytes, arena_triangle_bytes(w.primitive));
  const std::size_t arena = triangles * bytes;
  if (entries > banded_entries || arena > banded_arena) {  // (a frame that grew something already)
    banded_entries = std::max(banded_entries, entries);
    banded_arena = std::max(banded_arena, arena);
    for (Band& band : bands) band.bins.reserve(banded_entries, banded_arena);
  }
}

}  // namespace tr
