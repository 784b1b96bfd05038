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
  // A frame sent before the answer to the one ahead of it came queued behind that one on the link:
  // the time between the two answers is what the link took to carry it.
  if (answering_ && sent_at_[first_] < last_answer_) {
    const Clock::duration gap = t - last_answer_;
    link_time_ = link_time_ == Clock::duration::zero() ? gap : (3 * link_time_ + gap) / 4;
  }
  min_round_trip_ = answering_ ? std::min(min_round_trip_, round_trip) : round_trip;
  last_round_trip_ = round_trip;
  answering_ = true;
  if (answers_ < kCapacity) ++answers_;
  last_answer_ = t;
  first_ = (first_ + 1) % kCapacity;
  --count_;
}

bool TerminalFlow::may_send(Clock::time_point now, Clock::duration period) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!answering_) {
    // Before the first answer: two frames, then wait for it (on a slow link the first frame, the
    // whole screen, takes seconds, and the frames sent meanwhile had queued seconds deep), for
    // kFirstAnswerWait at most; a terminal that has not answered by then is taken not to, and
    // nothing is held back for it.
    if (silent_ || count_ < 2) return true;
    if (now - sent_at_[first_] < kFirstAnswerWait) return false;
    silent_ = true;
    return true;
  }
  // Frames are counted at the frame period, or at the time the link takes to carry one if that is
  // longer: on a slow link more frames on their way only queue.
  const Clock::duration step = std::max({period, link_time_, Clock::duration(std::chrono::milliseconds(1))});
  // One more frame for each answer so far (two after the first): the first round trip carried
  // the first frame, the whole screen, and is no measure of the link yet, nor is the link's time
  // per frame known before a second answer. At 200 kbit/s the first answer came after 0.6 s, let
  // 2 + 0.6 s / 16 ms = 38 frames go at once, and they queued 15 s deep (q took that long).
  const int64_t limit = std::min<int64_t>(2 + min_round_trip_ / step, 1 + answers_);
  if (count_ < limit) return true;
  // Frames are waiting: write them off if the terminal has gone quiet for the stall limit since it
  // last answered (or since the oldest of them went, if that is later).
  if (now - std::max(last_answer_, sent_at_[first_]) < stall_limit_locked()) return false;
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

TerminalFlow::Clock::duration TerminalFlow::last_round_trip() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return last_round_trip_;
}

TerminalFlow::Clock::duration TerminalFlow::stall_limit() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stall_limit_locked();
}

TerminalFlow::Clock::duration TerminalFlow::stall_limit_locked() const {
  return std::clamp<Clock::duration>(4 * last_round_trip_, kStall, kMaxStall);
}

}  // namespace tr
