#include "present/terminal_flow.h"

#include <algorithm>

namespace tr {

void TerminalFlow::sent(Clock::time_point t) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == kCapacity) {  // a terminal that does not answer: forget the oldest
    first_ = (first_ + 1) % kCapacity;
    --count_;
  }
  sent_at_[(first_ + count_) % kCapacity] = t;
  ++count_;
}

void TerminalFlow::withdraw() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (count_ > 0) --count_;  // the newest (zero: written off after a stall meanwhile)
}

void TerminalFlow::answered(Clock::time_point t) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (count_ == 0) return;  // (written off after a stall, or an answer to someone else's request)
  const Clock::duration round_trip = t - sent_at_[first_];
  min_round_trip_ = answering_ ? std::min(min_round_trip_, round_trip) : round_trip;
  answering_ = true;
  last_answer_ = t;
  first_ = (first_ + 1) % kCapacity;
  --count_;
}

bool TerminalFlow::may_send(Clock::time_point now, Clock::duration period) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!answering_) return true;
  const Clock::duration step = std::max<Clock::duration>(period, std::chrono::milliseconds(1));
  const int64_t limit = 2 + min_round_trip_ / step;
  if (count_ < limit) return true;
  // Frames are waiting: write them off if the terminal has gone quiet for kStall since it last
  // answered (or since the oldest of them went, if that is later).
  if (now - std::max(last_answer_, sent_at_[first_]) < kStall) return false;
  count_ = 0;
  last_answer_ = now;
  return true;
}

void TerminalFlow::forget_unanswered() {
  const std::lock_guard<std::mutex> lock(mutex_);
  count_ = 0;
}

int TerminalFlow::unanswered() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return count_;
}

bool TerminalFlow::answering() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return answering_;
}

TerminalFlow::Clock::duration TerminalFlow::min_round_trip() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return min_round_trip_;
}

}  // namespace tr
