// BandRows (pipeline/band_rows.h): how a banded frame deals its tile rows to the bands. The bytes of
// frames dealt either way are checked in test_backends.cpp; here, the deal itself.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "pipeline/band_rows.h"

namespace tr {
namespace {

// What each band was dealt of `cost` (per row).
std::vector<uint64_t> loads(const BandRows& rows, const std::vector<uint64_t>& cost, int bands) {
  std::vector<uint64_t> load(static_cast<std::size_t>(bands), 0);
  for (std::size_t r = 0; r < cost.size(); ++r) load[static_cast<std::size_t>(rows.band_of(static_cast<int>(r)))] += cost[r];
  return load;
}

// Records cost[r] for every row r, as shaded pixels.
void record_all(BandRows& rows, const std::vector<uint64_t>& cost) {
  for (std::size_t r = 0; r < cost.size(); ++r) rows.record(static_cast<int>(r), 0, cost[r], 0);
}

TEST(BandRows, FirstFrameDealsRowsInTurn) {
  BandRows rows;
  rows.deal(7, 3);
  EXPECT_FALSE(rows.by_cost());
  for (int r = 0; r < 7; ++r) EXPECT_EQ(rows.band_of(r), r % 3) << "row " << r;
}

TEST(BandRows, LaterFramesBalanceTheRecordedCost) {
  // Detail on the even rows, as when a model's dense part falls on them.
  const std::vector<uint64_t> cost = {900, 100, 900, 50, 900, 50, 900, 50, 100, 0};
  BandRows rows;
  rows.deal(10, 2);
  record_all(rows, cost);
  rows.deal(10, 2);
  ASSERT_TRUE(rows.by_cost());
  const std::vector<uint64_t> load = loads(rows, cost, 2);
  EXPECT_EQ(load[0] + load[1], 3950u);
  // Within one row's cost of each other; here the best split there is, 2000 against 1950 (in turn:
  // 3700 against 250).
  EXPECT_EQ(std::max(load[0], load[1]) - std::min(load[0], load[1]), 50u);
  // The weights: a bin entry counts kEntryCost pixels and a drawn tile kTileCost. In turn, band 0
  // has rows 0 and 2 (160 + 64) and band 1 row 1 (100); moving row 2 evens them (160 against 164).
  BandRows weighted;
  weighted.deal(3, 2);
  weighted.record(0, 10, 0, 0);
  weighted.record(1, 0, 100, 0);
  weighted.record(2, 0, 0, 1);
  weighted.deal(3, 2);
  EXPECT_EQ(weighted.band_of(0), 0);
  EXPECT_EQ(weighted.band_of(1), 1);
  EXPECT_EQ(weighted.band_of(2), 1);
}

// A band that took longer for the same cost (a slower or busier core) is dealt less; so is one that
// took longer before its rows. Rows move only while that brings the last end forward, and the
// times are smoothed over frames.
TEST(BandRows, ASlowerBandGetsFewerRows) {
  auto rows_of = [](const BandRows& r, int band) {
    int count = 0;
    for (int row = 0; row < 8; ++row) count += r.band_of(row) == band;
    return count;
  };
  BandRows rows;
  rows.deal(8, 2);
  record_all(rows, std::vector<uint64_t>(8, 100));
  rows.record_band(0, 0.0, 1e-3);
  rows.record_band(1, 0.0, 2e-3);  // half the speed for its four rows
  rows.deal(8, 2);
  // Band 0 ends at 1 ms, band 1 at 2 ms: one row moves (1.25 against 1.5 ms); a second would
  // leave 1.5 against 1.0, no earlier.
  EXPECT_EQ(rows_of(rows, 0), 5);
  EXPECT_EQ(rows_of(rows, 1), 3);

  BandRows late;
  late.deal(8, 2);
  record_all(late, std::vector<uint64_t>(8, 100));
  late.record_band(0, 0.0, 1e-3);
  late.record_band(1, 1e-3, 1e-3);  // as fast, but a millisecond late to its rows
  late.deal(8, 2);
  EXPECT_EQ(rows_of(late, 0), 6);  // 1.5 ms against 1.5 ms
  EXPECT_EQ(rows_of(late, 1), 2);

  // One frame in which a band starts late (its worker woken late) counts a quarter: band 1's 4 ms
  // wait weighs 1 ms, so it keeps two rows instead of losing all four.
  BandRows hiccup;
  hiccup.deal(8, 2);
  for (int frame = 0; frame < 2; ++frame) {
    record_all(hiccup, std::vector<uint64_t>(8, 100));
    hiccup.record_band(0, 0.0, 1e-3);
    hiccup.record_band(1, frame == 1 ? 4e-3 : 0.0, 1e-3);
    hiccup.deal(8, 2);
  }
  EXPECT_EQ(rows_of(hiccup, 0), 6);
  EXPECT_EQ(rows_of(hiccup, 1), 2);
}

TEST(BandRows, TheSameCostsGiveTheSameDeal) {
  const std::vector<uint64_t> cost = {5, 5, 5, 9, 1, 5, 5, 0, 9, 5, 5, 5};
  std::vector<int> first;
  for (int run = 0; run < 2; ++run) {
    BandRows rows;
    rows.deal(12, 3);
    record_all(rows, cost);
    rows.deal(12, 3);
    std::vector<int> dealt;
    for (int r = 0; r < 12; ++r) dealt.push_back(rows.band_of(r));
    if (run == 0) first = dealt;
    else EXPECT_EQ(dealt, first);
  }
  // Equal costs everywhere stay in turn.
  BandRows even;
  even.deal(6, 2);
  record_all(even, std::vector<uint64_t>(6, 7));
  even.deal(6, 2);
  for (int r = 0; r < 6; ++r) EXPECT_EQ(even.band_of(r), r % 2) << "row " << r;
}

TEST(BandRows, ANewGridOrBandCountOrAnEmptyFrameStartsInTurn) {
  BandRows rows;
  rows.deal(4, 2);
  record_all(rows, {1, 0, 0, 50});
  rows.deal(5, 2);  // one more row: the costs were of another grid
  EXPECT_FALSE(rows.by_cost());
  record_all(rows, {1, 0, 0, 0, 50});
  rows.deal(5, 3);  // another band count
  EXPECT_FALSE(rows.by_cost());
  rows.deal(5, 3);  // nothing recorded: an empty frame, or a frame not banded
  EXPECT_FALSE(rows.by_cost());
  for (int r = 0; r < 5; ++r) EXPECT_EQ(rows.band_of(r), r % 3);
  // Costs are forgotten once dealt: a row the next frame does not draw costs nothing.
  record_all(rows, {0, 0, 0, 0, 50});
  rows.deal(5, 3);
  EXPECT_TRUE(rows.by_cost());
  rows.deal(5, 3);
  EXPECT_FALSE(rows.by_cost());
}

}  // namespace
}  // namespace tr
