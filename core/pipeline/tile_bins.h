#pragma once
// Binning: every ScreenTriangle goes to the bins of the tiles it may cover. Each geometry chunk owns
// its arena and its per-tile lists (no atomics, no locks); a tile replays the chunks in order.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "raster.h"

namespace tr {

struct TileGrid {
  int tile_size = 64, shift = 6;
  int tiles_x = 0, tiles_y = 0;
  int width = 0, height = 0;

  TileGrid() = default;
  TileGrid(int w, int h, int tile);  // tile: a power of two in 16..128
  int count() const { return tiles_x * tiles_y; }
  TileRect rect(int tile) const;
  // The tile in column tx and row ty (binning knows them: no division).
  TileRect rect(int tx, int ty) const {
    const int x0 = tx << shift, y0 = ty << shift;
    return {x0, y0, x0 + tile_size < width ? x0 + tile_size : width, y0 + tile_size < height ? y0 + tile_size : height};
  }
};

// The tile rows of band `index` of `count`: those rows[r] gives it (BandRows), or without a table
// those with r % count == index (all rows when count is 1).
struct TileBand {
  int index = 0, count = 1;
  int mask = 0;                    // count - 1 when count is a power of two, else -1
  const uint16_t* rows = nullptr;  // band of each tile row, when dealt by a table

  TileBand() = default;
  TileBand(int band_index, int band_count, const uint16_t* row_table = nullptr)
      : index(band_index), count(band_count), mask((band_count & (band_count - 1)) == 0 ? band_count - 1 : -1), rows(row_table) {}

  // The band tile row r belongs to. (Asked for every triangle: for the usual power-of-two thread
  // counts a mask, not a division, which costs tens of cycles.)
  int band_of(int r) const { return rows ? rows[r] : mask >= 0 ? r & mask : r % count; }
  bool has_row(int r) const { return band_of(r) == index; }
};

struct BinStats {
  uint64_t entries = 0, full_tiles = 0;
};

// Cache-line aligned: neighbouring chunks run on different workers at the same time, and their
// write cursors must not share a line.
class alignas(64) ChunkBins {
 public:
  // Empties the chunk for a new frame, reserving bin entries for about one per input triangle. The
  // arena is not presized: most input triangles are culled, and a zero-filled arena of the worst
  // case would touch memory no frame uses; it grows geometrically, so a scene stops allocating after
  // its first frames.
  void reset(int tile_count, std::size_t expected_triangles = 0);
  // Room for `entries` bin entries and `arena_bytes` of triangles without allocating (after reset).
  void reserve(std::size_t entries, std::size_t arena_bytes);
  std::size_t entry_count() const { return entries_.size(); }

  // Room for one triangle of `bytes`; commit() keeps it, otherwise the next reserve reuses it.
  // (Inline: they run once per triangle, and the common case is a compare and an add.)
  ScreenTriangle* reserve(uint32_t bytes) {
    if (arena_.size() < used_ + bytes) grow(bytes);
    return reinterpret_cast<ScreenTriangle*>(arena_.data() + used_);
  }
  uint32_t commit(uint32_t bytes) {  // returns the triangle's reference (granule offset)
    const uint32_t ref = static_cast<uint32_t>(used_ / 16);
    used_ += bytes;
    if (used_ / 16 >= kBinFullTile) overflow();
    return ref;
  }

  // Bins the triangle committed as `ref` to the tiles it touches. Most triangles lie in one tile
  // and take the inline path.
  // Only tiles in `band`'s rows get it.
  void bin(const ScreenTriangle& t, uint32_t ref, const TileGrid& g, BinStats& stats, TileBand band = {}) {
    const int tx0 = t.bx0 >> g.shift, tx1 = (t.bx1 - 1) >> g.shift;
    const int ty0 = t.by0 >> g.shift, ty1 = (t.by1 - 1) >> g.shift;
    if (tx0 == tx1 && ty0 == ty1) {
      if (!band.has_row(ty0)) return;
      entries_.push_back({static_cast<uint32_t>(ty0 * g.tiles_x + tx0), ref});
      ++stats.entries;
      return;
    }
    bin_large(t, ref, g, stats, band);
  }

  // Sorts the references by tile (stable, so submission order is kept within a tile).
  void finalize(int tile_count);

  BinRange range(int tile) const {
    return {arena_.data(), sorted_.data() + offsets_[tile], offsets_[tile + 1] - offsets_[tile]};
  }
  uint32_t count(int tile) const { return offsets_[tile + 1] - offsets_[tile]; }

 private:
  struct Entry {
    uint32_t tile, ref;
  };
  void grow(uint32_t bytes);
  [[noreturn]] static void overflow();
  void bin_large(const ScreenTriangle& t, uint32_t ref, const TileGrid& g, BinStats& stats, TileBand band);

  std::vector<std::byte> arena_;
  std::size_t used_ = 0;
  std::vector<Entry> entries_;
  std::vector<uint32_t> offsets_, sorted_, cursor_;
};

}  // namespace tr
