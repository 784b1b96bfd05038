#include "pipeline/band_rows.h"

#include <algorithm>

namespace tr {

void BandRows::deal(int rows, int bands) {
  const std::size_t n = static_cast<std::size_t>(rows), nb = static_cast<std::size_t>(bands);
  by_cost_ = cost_.size() == n && bands_ == bands && std::any_of(cost_.begin(), cost_.end(), [](uint64_t c) { return c > 0; });
  if (by_cost_) {
    // Each band's time per unit of cost in the last frame, smoothed (one frame's timing is noisy,
    // and a rate that followed it would move rows back and forth). A band without a rate, which
    // drew nothing or was not timed, is taken to be as fast as the others.
    std::vector<double>& band_cost = finish_;  // (its room, until the estimate below needs it)
    band_cost.assign(nb, 0.0);
    for (std::size_t r = 0; r < n; ++r) band_cost[band_[r]] += static_cast<double>(cost_[r]);
    double sum = 0.0;
    int known = 0;
    for (std::size_t b = 0; b < nb; ++b) {
      if (band_cost[b] > 0.0 && rows_time_[b] > 0.0) {
        const double rate = rows_time_[b] / band_cost[b];
        rate_[b] = rate_[b] > 0.0 ? 0.75 * rate_[b] + 0.25 * rate : rate;
      }
      if (rate_[b] > 0.0) sum += rate_[b], ++known;
      // (The time before the rows too: one worker woken late must not give the next frame's rows
      // all to the others.)
      lead_[b] = lead_[b] < 0.0 ? before_[b] : 0.75 * lead_[b] + 0.25 * before_[b];
    }
    for (double& rate : rate_) {
      if (rate <= 0.0) rate = known ? sum / known : 1.0;
    }
    // Start from the last deal, and move rows from the band expected to end last to the one
    // expected to end first while that brings the last end forward by more than kMargin. Rows stay
    // with their band otherwise: a row's tiles that move to another core leave their colour and
    // depth in the first core's cache (dealing every frame afresh, largest first, cost spot-1080p
    // 3-9% on two evenly fast cores).
    finish_.assign(lead_.begin(), lead_.end());
    for (std::size_t r = 0; r < n; ++r) finish_[band_[r]] += rate_[band_[r]] * static_cast<double>(cost_[r]);
    for (std::size_t moves = 0; moves < n; ++moves) {
      const std::size_t hi = static_cast<std::size_t>(std::max_element(finish_.begin(), finish_.end()) - finish_.begin());
      const std::size_t lo = static_cast<std::size_t>(std::min_element(finish_.begin(), finish_.end()) - finish_.begin());
      // The row of `hi` whose move leaves the later of the two ends earliest.
      std::size_t best = n;
      double best_end = finish_[hi] * (1.0 - kMargin);
      for (std::size_t r = 0; r < n; ++r) {
        if (band_[r] != hi || cost_[r] == 0) continue;
        const double c = static_cast<double>(cost_[r]);
        const double end = std::max(finish_[hi] - rate_[hi] * c, finish_[lo] + rate_[lo] * c);
        if (end < best_end) best = r, best_end = end;
      }
      if (best == n) break;
      const double c = static_cast<double>(cost_[best]);
      finish_[hi] -= rate_[hi] * c;
      finish_[lo] += rate_[lo] * c;
      band_[best] = static_cast<uint16_t>(lo);
    }
  } else {
    rate_.assign(nb, 0.0);
    lead_.assign(nb, -1.0);  // (none yet)
    finish_.assign(nb, 0.0);  // (sized here: a steady-state frame allocates nothing)
    band_.resize(n);
    for (std::size_t r = 0; r < n; ++r) band_[r] = static_cast<uint16_t>(r % nb);
  }
  cost_.assign(n, 0);
  before_.assign(nb, 0.0);
  rows_time_.assign(nb, 0.0);
  bands_ = bands;
}

}  // namespace tr
