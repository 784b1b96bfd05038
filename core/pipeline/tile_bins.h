#pragma once
// Binning: every ScreenTriangle goes to the bins of the tiles it may cover. Each geometry chunk owns
// its arena and its per-tile lists (no atomics, no locks); a tile replays the chunks in order.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/raster.h"

namespace tr {

struct TileGrid {
  int tile_size = 64, shift = 6;
  int tiles_x = 0, tiles_y = 0;
  int width = 0, height = 0;

  TileGrid() = default;
  TileGrid(int w, int h, int tile);  // tile: a power of two in 16..128
  int count() const { return tiles_x * tiles_y; }
  TileRect rect(int tile) const;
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

  // Room for one triangle of `bytes`; commit() keeps it, otherwise the next reserve reuses it.
  ScreenTriangle* reserve(uint32_t bytes);
  uint32_t commit(uint32_t bytes);  // returns the triangle's reference (granule offset)

  // Bins the triangle committed as `ref` to the tiles it touches.
  void bin(const ScreenTriangle& t, uint32_t ref, const TileGrid& grid, BinStats& stats);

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
  std::vector<std::byte> arena_;
  std::size_t used_ = 0;
  std::vector<Entry> entries_;
  std::vector<uint32_t> offsets_, sorted_, cursor_;
};

}  // namespace tr
