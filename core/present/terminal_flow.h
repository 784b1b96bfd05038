#pragma once
// How many frames may be on their way to the terminal at once. Over ssh the pty is always writable
// (sshd reads ahead into its channel and socket buffers), so write() alone let a slow link queue
// seconds of frames, and every key took that long to show: at 3 Mbit/s the demo's output went on
// for 2.5 s after it ended. So each frame sent ends with a device status request
// (ConsolePresenter::Options::status_requests), which the terminal answers, in order, once it has
// read that frame; a frame goes only while fewer than
//     2 + (the shortest round trip seen) / (the frame period)
// are unanswered (or, where the link takes longer than a period to carry a frame, that time in
// place of the period): enough to keep the link busy at the frame rate when it can carry it, and
// no more than a frame or two queued when it cannot. That number is reached one frame an answer
// (as TCP's slow start: it doubles every round trip), from two after the first answer. Until the terminal first answers, two frames
// go and then wait for it, kFirstAnswerWait at most; one that has not answered by then (it never
// does) has nothing held back. If answers stop (none for stall_limit() with frames
// waiting), the unanswered frames are written off so that the picture keeps moving. The limit is
// kStall or four times the last round trip, whichever is longer (at most kMaxStall): on a link
// whose frames take 2 s to arrive, a fixed second wrote them off one after another, and seconds of
// frames piled up again.
#include <chrono>
#include <cstdint>
#include <mutex>

namespace tr {

class TerminalFlow {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr auto kStall = std::chrono::seconds(1);
  static constexpr auto kMaxStall = std::chrono::seconds(8);
  static constexpr auto kFirstAnswerWait = std::chrono::seconds(2);
  static constexpr int kCapacity = 64;  // requests remembered; beyond, the oldest are forgotten

  // A frame ending with a status request is about to be written (from any thread). Counted before
  // the write: the terminal may answer before write() returns, and an answer read before its
  // request was counted was taken for nobody's (the demo then waited a second for it at the end).
  void sent(Clock::time_point t);
  // The frame just counted by sent() was not written after all (dropped, empty, or its tail never
  // went): its request is taken back.
  void withdraw();
  // The terminal answered the oldest request still unanswered (ignored when none is).
  void answered(Clock::time_point t);
  // Whether another frame may be sent at `now`, frames being meant every `period` (zero: as fast as
  // they come, counted as 1 ms).
  bool may_send(Clock::time_point now, Clock::duration period);

  // After SIGCONT: the answers were read by the stop (Terminal::note_status_request_sent) or are lost.
  void forget_unanswered();

  int unanswered() const;
  bool answering() const;                  // the terminal has answered at least once
  Clock::duration min_round_trip() const;  // zero until then
  Clock::duration last_round_trip() const;  // of the latest answer; zero until then
  Clock::duration stall_limit() const;      // see above

 private:
  Clock::duration stall_limit_locked() const;
  mutable std::mutex mutex_;
  Clock::time_point sent_at_[kCapacity];
  int first_ = 0, count_ = 0;  // the unanswered requests, oldest first, in a ring
  bool answering_ = false;
  int answers_ = 0;  // answers so far (up to kCapacity): the ramp of the limit
  bool silent_ = false;  // no answer within kFirstAnswerWait: nothing held back
  Clock::duration min_round_trip_{}, last_round_trip_{};
  Clock::duration link_time_{};  // what the link takes to carry a frame, from queued frames' answers
  Clock::time_point last_answer_{};
};

}  // namespace tr
