#pragma once
// Which band of a banded frame (frame/banded_frame.cpp) draws each tile row. A band's worker sets up and
// draws only the triangles that reach its rows, so its time follows the work in them and the speed
// of the core it runs on. Dealing the rows in turn (row r to band r % n) leaves one band later
// whenever the model's detail falls unevenly on odd and even rows, or one core is slower (on the
// virtual machine here one vCPU ran 20-35% slower than the other for minutes at a time). So after a
// first frame dealt in turn, each frame moves rows from the band expected to end last to the one
// expected to end first, expecting from the frames before: what each row cost (counted: bin
// entries, shaded pixels and drawn tiles, see kEntryCost) and how long each band took for its rows'
// cost and before them.
// Which band draws a row never changes the bytes: each tile is drawn by one band, with its
// triangles in order.
#include <cstdint>
#include <vector>

namespace tr {

class BandRows {
 public:
  // Weights of a row's work, in shaded pixels. A bin entry stands for the triangle's setup and its
  // raster setup in that tile, about the time of 16 Phong-lit pixels (Stage/ benchmarks, bunny); a
  // drawn tile's clear and pass, for 64.
  static constexpr uint32_t kEntryCost = 16, kTileCost = 64;
  // A row moves to another band only when that brings the frame's expected end forward by more
  // than this share.
  static constexpr double kMargin = 0.02;

  // Deals the rows of the next frame: `rows` tile rows to `bands` bands (at most 65,535). By what
  // record() and record_band() kept when the last frame had the same rows and bands and drew
  // something (the times smoothed over the frames since the grid or band count last changed); in
  // turn otherwise. Then forgets the costs (a row the next frame skips costs 0).
  void deal(int rows, int bands);

  // The band of each row, for the frame dealt last.
  const uint16_t* table() const { return band_.data(); }
  int band_of(int row) const { return band_[static_cast<std::size_t>(row)]; }
  // Whether that deal used the last frame (false: rows in turn).
  bool by_cost() const { return by_cost_; }

  // What drawing `row` cost in the frame being drawn. Each row is drawn by one band, and each band
  // records only its own, so bands may record concurrently.
  void record(int row, uint64_t entries, uint64_t pixels_shaded, int tiles_drawn) {
    cost_[static_cast<std::size_t>(row)] = entries * kEntryCost + pixels_shaded + static_cast<uint64_t>(tiles_drawn) * kTileCost;
  }
  // How long `band` took in the frame being drawn: from the frame's start to its first row's setup
  // (its vertices and its share of the culling, which do not depend on its rows), and for its rows.
  void record_band(int band, double before_rows_s, double rows_s) {
    before_[static_cast<std::size_t>(band)] = before_rows_s;
    rows_time_[static_cast<std::size_t>(band)] = rows_s;
  }

 private:
  std::vector<uint16_t> band_;
  std::vector<uint64_t> cost_;
  std::vector<double> before_, rows_time_;  // this frame's, per band (record_band)
  std::vector<double> rate_;                // seconds per unit of cost, per band, smoothed over frames
  std::vector<double> lead_;                // seconds before the rows, per band, smoothed likewise
  std::vector<double> finish_;              // the deal's estimate, per band
  int bands_ = 0;
  bool by_cost_ = false;
};

}  // namespace tr
