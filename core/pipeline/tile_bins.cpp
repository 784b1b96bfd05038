#include "pipeline/tile_bins.h"

#include <algorithm>
#include <stdexcept>

#include "pipeline/edge_function.h"

namespace tr {

TileGrid::TileGrid(int w, int h, int tile) : tile_size(tile), width(w), height(h) {
  if (tile < 16 || tile > 128 || (tile & (tile - 1)) != 0) {
    throw std::invalid_argument("tile size must be a power of two from 16 to 128");
  }
  shift = 0;
  while ((1 << shift) < tile) ++shift;
  tiles_x = (w + tile - 1) >> shift;
  tiles_y = (h + tile - 1) >> shift;
}

TileRect TileGrid::rect(int tile) const { return rect(tile % tiles_x, tile / tiles_x); }

void ChunkBins::reset(int tile_count, std::size_t expected_triangles) {
  used_ = 0;
  entries_.clear();
  entries_.reserve(expected_triangles + expected_triangles / 4);
  offsets_.assign(static_cast<std::size_t>(tile_count) + 1, 0);
  sorted_.clear();
}

void ChunkBins::reserve(std::size_t entries, std::size_t arena_bytes) {
  entries_.reserve(entries);
  sorted_.reserve(entries);
  if (arena_.size() < arena_bytes) arena_.resize(arena_bytes);
}

void ChunkBins::grow(uint32_t bytes) {
  arena_.resize(std::max<std::size_t>(used_ + bytes, arena_.size() * 2 + 4096));
}

void ChunkBins::overflow() { throw std::length_error("geometry chunk arena overflow"); }

void ChunkBins::bin_large(const ScreenTriangle& t, uint32_t ref, const TileGrid& g, BinStats& stats, TileBand band) {
  const int tx0 = t.bx0 >> g.shift, tx1 = (t.bx1 - 1) >> g.shift;
  const int ty0 = t.by0 >> g.shift, ty1 = (t.by1 - 1) >> g.shift;
  // Larger triangles: test the extreme pixel centres of each tile (an affine function is extreme
  // at a rectangle's corners). Some edge negative at all four -> no pixel; all edges non-negative
  // at all four -> every pixel covered, and the tile gets the no-coverage-test fast path.
  const EdgeFunctions e = make_edge_functions(t.x, t.y);
  for (int ty = ty0; ty <= ty1; ++ty) {
    if (!band.has_row(ty)) continue;
    for (int tx = tx0; tx <= tx1; ++tx) {
      const int tile = ty * g.tiles_x + tx;
      const TileRect r = g.rect(tx, ty);
      // Corners of the tile clipped to the triangle's box for rejection, of the whole tile for "full".
      const int64_t rx0 = pixel_centre_fixed(std::max<int>(r.x0, t.bx0)), rx1 = pixel_centre_fixed(std::min<int>(r.x1, t.bx1) - 1);
      const int64_t ry0 = pixel_centre_fixed(std::max<int>(r.y0, t.by0)), ry1 = pixel_centre_fixed(std::min<int>(r.y1, t.by1) - 1);
      const int64_t fx0 = pixel_centre_fixed(r.x0), fx1 = pixel_centre_fixed(r.x1 - 1);
      const int64_t fy0 = pixel_centre_fixed(r.y0), fy1 = pixel_centre_fixed(r.y1 - 1);
      bool reject = false;
      // A tile that the triangle's pixel box does not contain has pixels it cannot cover, so only
      // tiles inside the box are tested for "full" (most straddling triangles are small).
      bool full = t.bx0 <= r.x0 && r.x1 <= t.bx1 && t.by0 <= r.y0 && r.y1 <= t.by1;
      for (int i = 0; i < 3 && !reject; ++i) {
        const int64_t bmax = std::max(e.eval(i, rx0, ry0), std::max(e.eval(i, rx1, ry0), std::max(e.eval(i, rx0, ry1), e.eval(i, rx1, ry1))));
        if (bmax < 0) reject = true;
        if (!full) continue;
        const int64_t fmin = std::min(e.eval(i, fx0, fy0), std::min(e.eval(i, fx1, fy0), std::min(e.eval(i, fx0, fy1), e.eval(i, fx1, fy1))));
        if (fmin < 0) full = false;
      }
      if (reject) continue;
      entries_.push_back({static_cast<uint32_t>(tile), full ? (ref | kBinFullTile) : ref});
      ++stats.entries;
      if (full) ++stats.full_tiles;
    }
  }
}

void ChunkBins::finalize(int tile_count) {
  // Counting sort by tile: stable, so each tile's references stay in submission order.
  std::fill(offsets_.begin(), offsets_.end(), 0u);
  for (const Entry& en : entries_) ++offsets_[en.tile + 1];
  for (int i = 0; i < tile_count; ++i) offsets_[i + 1] += offsets_[i];
  sorted_.resize(entries_.size());
  cursor_.assign(offsets_.begin(), offsets_.end() - 1);
  for (const Entry& en : entries_) sorted_[cursor_[en.tile]++] = en.ref;
}

}  // namespace tr
