// TerminalFlow: how many frames may be on their way to the terminal, from the answers to the
// status requests that end them, on made-up clocks.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <deque>

#include "present/terminal_flow.h"

namespace tr {
namespace {

using namespace std::chrono_literals;
using Clock = TerminalFlow::Clock;

// A link that carries one frame at a time, `per_frame` each, `latency` each way, and a demo that
// has a frame ready every `period` (every 1 ms when zero) and sends it when the flow allows: how
// many frames were unanswered at most, how long it took to get there, and how many went.
struct LinkRun {
  int most_unanswered = 0, frames = 0;
  Clock::duration ramp_time{};
};
LinkRun run_link(Clock::duration per_frame, Clock::duration latency, Clock::duration period, Clock::duration length) {
  TerminalFlow f;
  LinkRun run;
  std::deque<Clock::time_point> answers;  // when each frame's answer comes back, in order
  Clock::time_point link_free{};
  const Clock::duration tick = 100us, every = period > Clock::duration::zero() ? period : Clock::duration(1ms);
  Clock::time_point next_frame{};
  for (Clock::time_point t{}; t < Clock::time_point{} + length; t += tick) {
    while (!answers.empty() && answers.front() <= t) {
      f.answered(answers.front());
      answers.pop_front();
    }
    if (t < next_frame || !f.may_send(t, period)) continue;
    next_frame = t + every;
    f.sent(t);
    ++run.frames;
    const Clock::time_point arrived = std::max(t + latency, link_free) + per_frame;
    link_free = arrived;
    answers.push_back(arrived + latency);
    if (f.unanswered() > run.most_unanswered) {
      run.most_unanswered = f.unanswered();
      run.ramp_time = t - Clock::time_point{};
    }
  }
  return run;
}

// Before the first answer two frames go, then wait for it: kFirstAnswerWait at most, after which
// nothing is held back for a terminal that does not answer.
TEST(TerminalFlow, WaitsForTheFirstAnswerThenHoldsNothingBackIfNoneComes) {
  TerminalFlow f;
  const Clock::time_point t0{};
  EXPECT_TRUE(f.may_send(t0, 16ms));
  f.sent(t0);
  EXPECT_TRUE(f.may_send(t0 + 1ms, 16ms));
  f.sent(t0 + 1ms);
  EXPECT_FALSE(f.may_send(t0 + 2ms, 16ms));
  EXPECT_FALSE(f.may_send(t0 + TerminalFlow::kFirstAnswerWait - 1ms, 16ms));
  const Clock::time_point t1 = t0 + TerminalFlow::kFirstAnswerWait;
  for (int i = 0; i < 200; ++i) {  // more than it remembers: the oldest are forgotten
    EXPECT_TRUE(f.may_send(t1 + i * 1ms, 16ms));
    f.sent(t1 + i * 1ms);
  }
  EXPECT_FALSE(f.answering());
  EXPECT_EQ(f.unanswered(), TerminalFlow::kCapacity);
  EXPECT_EQ(f.min_round_trip(), Clock::duration::zero());
  // A first answer that does come, late, starts the flow.
  TerminalFlow g;
  g.sent(t0);
  g.sent(t0 + 16ms);
  EXPECT_FALSE(g.may_send(t0 + 1s, 16ms));
  g.answered(t0 + 1500ms);
  EXPECT_TRUE(g.answering());
  EXPECT_TRUE(g.may_send(t0 + 1500ms, 16ms));
}

// Frames queued on a link slower than the frame rate: the time between their answers is what the
// link takes a frame, and it counts in place of the period (60 fps over a link taking 250 ms a
// frame with a 500 ms round trip: 2 + 2 frames on their way, not 2 + 31).
TEST(TerminalFlow, ASlowLinkCountsFramesAtItsOwnPace) {
  const Clock::time_point t0{};
  TerminalFlow f;
  f.sent(t0);
  f.sent(t0 + 16ms);
  f.answered(t0 + 500ms);
  for (int i = 0; i < 8; ++i) {  // each queued behind the one before
    f.sent(t0 + 500ms + i * 1ms);
    f.answered(t0 + 750ms + i * 250ms);
  }
  int sent = 0;
  const Clock::time_point t = t0 + 3s;
  while (f.may_send(t, 16ms) && sent < 40) f.sent(t), ++sent;
  EXPECT_EQ(f.unanswered(), 4);
}

// A fast terminal (answers within a frame) is never waited for; a slow link's frames are held to
// two on their way; a long round trip on a fast link allows as many as fill it at the frame rate.
TEST(TerminalFlow, AllowsTwoFramesPlusTheRoundTripsWorth) {
  const Clock::time_point t0{};
  {
    TerminalFlow f;
    Clock::time_point t = t0;
    for (int i = 0; i < 50; ++i, t += 16ms) {
      ASSERT_TRUE(f.may_send(t, 16ms)) << i;
      f.sent(t);
      f.answered(t + 1ms);
    }
    EXPECT_TRUE(f.answering());
    EXPECT_EQ(f.min_round_trip(), 1ms);
    EXPECT_EQ(f.unanswered(), 0);
  }
  {
    TerminalFlow f;  // round trip 5 ms (under a 16 ms frame): at most 2 + 0 frames unanswered
    f.sent(t0);
    f.answered(t0 + 5ms);
    f.sent(t0 + 16ms);
    EXPECT_TRUE(f.may_send(t0 + 32ms, 16ms));
    f.sent(t0 + 32ms);
    EXPECT_FALSE(f.may_send(t0 + 48ms, 16ms));
    EXPECT_FALSE(f.may_send(t0 + 500ms, 16ms));
    f.answered(t0 + 510ms);  // the link drained one: one more may go
    EXPECT_EQ(f.unanswered(), 1);
    EXPECT_TRUE(f.may_send(t0 + 511ms, 16ms));
    EXPECT_EQ(f.min_round_trip(), 5ms);  // the queued frame's long wait does not raise it
  }
  {
    // Round trip 100 ms at 60 fps: up to 2 + 6 frames may be on their way once the ramp (one more
    // an answer) is there, which takes under half a second; the 60 frames a second all go (about
    // 100 / 16 are on their way).
    const LinkRun run = run_link(Clock::duration(100us), 50ms, 16ms, 3s);
    EXPECT_GE(run.most_unanswered, 6);
    EXPECT_LE(run.most_unanswered, 8);
    EXPECT_LT(run.ramp_time, 600ms);
    EXPECT_GE(run.frames, 3000 / 16 - 10);
    // Uncapped (period 0) counts frames as 1 ms apart: up to 2 + 20 for a 20 ms round trip.
    const LinkRun uncapped = run_link(Clock::duration(100us), 10ms, Clock::duration::zero(), 1s);
    EXPECT_GE(uncapped.most_unanswered, 20);
    EXPECT_LE(uncapped.most_unanswered, 22);
    EXPECT_GE(uncapped.frames, 780);  // (about 850 without the ramp in this model, 813 with it)
  }
}

// The first answer is no measure of a slow link: its round trip carried the first frame, the
// whole screen. At 200 kbit/s (0.6 s a frame) it had let 2 + 0.6 s / 16 ms = 38 frames go at once,
// 15 s of them queued; now no more than three are on their way at any time, and each answer lets
// one more go.
TEST(TerminalFlow, TheFirstAnswerDoesNotLetABacklogThrough) {
  const LinkRun run = run_link(600ms, 10ms, 16ms, 10s);
  EXPECT_LE(run.most_unanswered, 3);
  EXPECT_GE(run.frames, 15);  // the link kept busy: 10 s / 0.6 s, less the first answer's wait
}

// A terminal that stops answering holds frames back for kStall at the most, then they are written
// off and frames go again; a late answer to a written-off request is ignored.
TEST(TerminalFlow, WritesOffUnansweredFramesAfterAStall) {
  const Clock::time_point t0{};
  TerminalFlow f;
  f.sent(t0);
  f.answered(t0 + 1ms);
  f.sent(t0 + 10ms);
  f.sent(t0 + 20ms);
  EXPECT_FALSE(f.may_send(t0 + 30ms, 16ms));
  // (kStall from the oldest unanswered frame's sending, which is later than the last answer)
  EXPECT_FALSE(f.may_send(t0 + 10ms + TerminalFlow::kStall - 1ms, 16ms));
  EXPECT_TRUE(f.may_send(t0 + 10ms + TerminalFlow::kStall, 16ms));
  EXPECT_EQ(f.unanswered(), 0);
  f.answered(t0 + 2s);
  EXPECT_EQ(f.unanswered(), 0);
  EXPECT_EQ(f.min_round_trip(), 1ms);
}

// On a slow link (answers 2 s after their frames) frames are held back for four round trips, not
// one second: written off every second, they had piled up seconds deep.
TEST(TerminalFlow, TheStallLimitGrowsWithTheRoundTrip) {
  const Clock::time_point t0{};
  TerminalFlow f;
  EXPECT_EQ(f.stall_limit(), TerminalFlow::kStall);
  f.sent(t0);
  f.answered(t0 + 2s);
  EXPECT_EQ(f.last_round_trip(), 2s);
  EXPECT_EQ(f.stall_limit(), 8s);
  int sent = 0;  // (at 1 fps 2 + 2 frames may be on their way, but after one answer the ramp allows 2)
  while (f.may_send(t0 + 2s, 1s) && sent < 10) f.sent(t0 + 2s), ++sent;
  EXPECT_EQ(sent, 2);
  EXPECT_FALSE(f.may_send(t0 + 2s + 8s - 1ms, 1s));
  EXPECT_TRUE(f.may_send(t0 + 2s + 8s, 1s));
  // Capped: a terminal that took a minute once is written off after kMaxStall.
  f.sent(t0 + 10s);
  f.answered(t0 + 70s);
  EXPECT_EQ(f.stall_limit(), TerminalFlow::kMaxStall);
}

// A request counted before its frame's write and taken back when the frame did not go (dropped,
// empty, or its tail never written) is not waited for; the answers to the others still match
// them oldest first.
TEST(TerminalFlow, AWithdrawnRequestIsNotWaitedFor) {
  const Clock::time_point t0{};
  TerminalFlow f;
  f.sent(t0);
  f.answered(t0 + 2ms);
  f.sent(t0 + 16ms);  // goes
  f.sent(t0 + 32ms);  // dropped
  f.withdraw();
  EXPECT_EQ(f.unanswered(), 1);
  f.answered(t0 + 20ms);  // the frame of 16 ms: a round trip of 4 ms
  EXPECT_EQ(f.unanswered(), 0);
  EXPECT_EQ(f.min_round_trip(), 2ms);
  f.withdraw();  // nothing left to take back
  EXPECT_EQ(f.unanswered(), 0);
  f.sent(t0 + 48ms);
  f.answered(t0 + 49ms);
  EXPECT_EQ(f.min_round_trip(), 1ms);
}

}  // namespace
}  // namespace tr
