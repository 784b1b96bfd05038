// The Terminal: the environment and locale read before it is touched, the input decoder, and a
// pseudo-terminal's modes, input and output on entering, on signals (Ctrl-C, Ctrl-Z, fatal ones)
// and on giving it back. The test plays the terminal on the pty's master side.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include "present/terminal.h"

namespace tr {
namespace {
TEST(Terminal, EnvironmentDetection) {
  EXPECT_TRUE(terminal_env_from("truecolor", "xterm", nullptr).truecolor);
  EXPECT_TRUE(terminal_env_from("24bit", "xterm", nullptr).truecolor);
  EXPECT_FALSE(terminal_env_from("yes", "xterm-256color", nullptr).truecolor);
  EXPECT_FALSE(terminal_env_from(nullptr, "xterm", nullptr).truecolor);
  EXPECT_TRUE(terminal_env_from(nullptr, "xterm", "1").no_color);
  EXPECT_FALSE(terminal_env_from(nullptr, "xterm", "").no_color);
  EXPECT_TRUE(terminal_env_from(nullptr, "dumb", nullptr).dumb);
  EXPECT_TRUE(terminal_env_from(nullptr, nullptr, nullptr).dumb);
  EXPECT_FALSE(terminal_env_from(nullptr, "tmux-256color", nullptr).dumb);
}

// LC_ALL, else LC_CTYPE, else LANG, the first set and not empty; its name says UTF-8 or not.
TEST(Terminal, LocaleCharset) {
  EXPECT_TRUE(locale_charset_from(nullptr, nullptr, "C.UTF-8").utf8);
  EXPECT_TRUE(locale_charset_from(nullptr, nullptr, "en_US.utf8").utf8);
  EXPECT_TRUE(locale_charset_from(nullptr, nullptr, "de_DE.Utf-8@euro").utf8);
  EXPECT_FALSE(locale_charset_from(nullptr, nullptr, "C").utf8);
  EXPECT_FALSE(locale_charset_from(nullptr, nullptr, "en_US.ISO-8859-1").utf8);
  EXPECT_FALSE(locale_charset_from(nullptr, nullptr, nullptr).utf8);
  const LocaleCharset all = locale_charset_from("POSIX", "en_US.UTF-8", "C.UTF-8");
  EXPECT_FALSE(all.utf8);
  EXPECT_EQ(all.variable, "LC_ALL");
  EXPECT_EQ(all.value, "POSIX");
  const LocaleCharset ctype = locale_charset_from("", "en_US.UTF-8", "C");
  EXPECT_TRUE(ctype.utf8);
  EXPECT_EQ(ctype.variable, "LC_CTYPE");
  EXPECT_EQ(locale_charset_from(nullptr, nullptr, nullptr).variable, "LANG");
}

std::vector<InputEvent> decode_all(InputDecoder& d, std::string_view bytes) {
  InputEvent ev[64];
  const int n = d.decode(bytes.data(), bytes.size(), ev, 64);
  return {ev, ev + n};
}

TEST(Terminal, DecodesKeys) {
  InputDecoder d;
  auto ev = decode_all(d, "\x1b[A\x1b[B\x1bOC\x1b[1;5DwaSd+-q \x0c");
  ASSERT_EQ(ev.size(), 13u);
  EXPECT_EQ(ev[0].key, Key::Up);
  EXPECT_EQ(ev[1].key, Key::Down);
  EXPECT_EQ(ev[2].key, Key::Right);
  EXPECT_EQ(ev[3].key, Key::Left);
  const char chars[] = "waSd+-q ";
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(ev[4 + i].key, Key::Char);
    EXPECT_EQ(ev[4 + i].ch, chars[i]);
  }
  EXPECT_EQ(ev[12].key, Key::Ctrl);
  EXPECT_EQ(ev[12].ch, 'l');
}

TEST(Terminal, LoneEscapeAndSplitSequences) {
  InputDecoder d;
  // A lone ESC waits for what may follow it; with nothing more it is the Escape key.
  EXPECT_TRUE(decode_all(d, "\x1b").empty());
  ASSERT_TRUE(d.holds_escape());
  InputEvent esc[4];
  ASSERT_EQ(d.finish_escape(esc, 4), 1);
  EXPECT_EQ(esc[0].key, Key::Escape);
  EXPECT_FALSE(d.holds_escape());
  // An arrow cut right after its ESC (a burst of held keys, read 512 bytes at a time) is an arrow.
  EXPECT_TRUE(decode_all(d, "\x1b[A\x1b").size() == 1);
  auto ev = decode_all(d, "[Bq");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].key, Key::Down);
  EXPECT_EQ(ev[1].ch, 'q');
  // Alt+key is skipped; two ESC presses are an Escape, then a lone ESC that waits.
  ev = decode_all(d, "\x1bxw\x1b\x1b");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].ch, 'w');
  EXPECT_EQ(ev[1].key, Key::Escape);
  EXPECT_TRUE(d.holds_escape());
  ASSERT_EQ(d.finish_escape(esc, 4), 1);
  // A broken sequence and a control key before a lone ESC, in one carried read.
  EXPECT_TRUE(decode_all(d, "\x1b[").empty());
  ev = decode_all(d, "\x01\x1b");
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].key, Key::Ctrl);
  EXPECT_TRUE(d.holds_escape());
  ASSERT_EQ(d.finish_escape(esc, 4), 1);
  // A sequence cut by the read boundary is completed by the next read, not taken as Esc.
  EXPECT_TRUE(decode_all(d, "x\x1b[").size() == 1);
  ev = decode_all(d, "Aq");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].key, Key::Up);
  EXPECT_EQ(ev[1].ch, 'q');
  // Unknown sequences are skipped whole.
  ev = decode_all(d, "\x1b[15~\x1b[?2026;2$yw");
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].ch, 'w');
}

// ESC[0n, the answer to a status request, is an event of its own, never a key; other status
// answers (a cursor report, ESC[3n) are skipped.
TEST(Terminal, DecodesStatusReports) {
  InputDecoder d;
  auto ev = decode_all(d, "\x1b[0nq\x1b[3n\x1b[12;40R\x1b[0n");
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].key, Key::StatusReport);
  EXPECT_EQ(ev[1].key, Key::Char);
  EXPECT_EQ(ev[1].ch, 'q');
  EXPECT_EQ(ev[2].key, Key::StatusReport);
  // Cut by a read boundary.
  EXPECT_TRUE(decode_all(d, "\x1b[0").empty());
  ev = decode_all(d, "n");
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].key, Key::StatusReport);
}

TEST(Terminal, DecodesSgrMouse) {
  InputDecoder d;
  auto ev = decode_all(d, "\x1b[<64;10;5M\x1b[<65;10;5M");
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].key, Key::WheelUp);
  EXPECT_EQ(ev[1].key, Key::WheelDown);
  // Press at (10,5), drag to (13,4), then (13,6) in a later read, release.
  ev = decode_all(d, "\x1b[<0;10;5M\x1b[<32;13;4M");
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].key, Key::Drag);
  EXPECT_EQ(ev[0].dx, 3);
  EXPECT_EQ(ev[0].dy, -1);
  ev = decode_all(d, "\x1b[<32;13;");
  EXPECT_TRUE(ev.empty());
  ev = decode_all(d, "6M\x1b[<0;13;6m\x1b[<32;20;20M");
  ASSERT_EQ(ev.size(), 1u);  // the motion after the release is a new drag start, not a move
  EXPECT_EQ(ev[0].dx, 0);
  EXPECT_EQ(ev[0].dy, 2);
}

// A pseudo-terminal pair: the Terminal uses the slave, the test plays the terminal on the master.
struct Pty {
  int master = -1, slave = -1;
  Pty() {
    master = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0) return;
    slave = ::open(::ptsname(master), O_RDWR | O_NOCTTY);
    ::fcntl(master, F_SETFL, O_NONBLOCK);
  }
  ~Pty() {
    if (slave >= 0) ::close(slave);
    if (master >= 0) ::close(master);
  }
  std::string read_master(int wait_ms = 200) {
    std::string out;
    for (;;) {
      pollfd pfd{master, POLLIN, 0};
      if (::poll(&pfd, 1, wait_ms) <= 0) break;
      char buf[4096];
      const ssize_t n = ::read(master, buf, sizeof(buf));
      if (n <= 0) break;
      out.append(buf, std::size_t(n));
      wait_ms = 20;
    }
    return out;
  }
  bool canonical() const {
    termios t{};
    ::tcgetattr(slave, &t);
    return (t.c_lflag & ICANON) && (t.c_lflag & ECHO);
  }
};

TEST(Terminal, RestoreStringGivesTheTerminalBack) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  Terminal term({.in_fd = pty.slave, .out_fd = pty.slave, .mouse = true});
  const std::string_view r = term.restore_string();
  EXPECT_NE(r.find("\x1b[?1049l"), std::string_view::npos);
  EXPECT_NE(r.find("\x1b[?25h"), std::string_view::npos);
  EXPECT_NE(r.find("\x1b[0m"), std::string_view::npos);
  EXPECT_NE(r.find("\x1b[?1006l"), std::string_view::npos);
  EXPECT_NE(r.find("\x1b[?2026l"), std::string_view::npos);
  // Leaving the alternate screen comes last: anything after it would land on the user's screen.
  EXPECT_EQ(r.substr(r.size() - 8), "\x1b[?1049l");
}

TEST(Terminal, EntersRawModeReadsKeysAndRestores) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  ASSERT_TRUE(Terminal::is_terminal(pty.slave));
  ASSERT_TRUE(pty.canonical());
  winsize ws{};
  ws.ws_col = 91;
  ws.ws_row = 33;
  ::ioctl(pty.slave, TIOCSWINSZ, &ws);
  {
    Terminal term({.in_fd = pty.slave, .out_fd = pty.slave, .mouse = true});
    EXPECT_THROW(Terminal({.in_fd = pty.slave, .out_fd = pty.slave}), std::runtime_error);
    EXPECT_EQ(pty.read_master(), term.enter_string());
    EXPECT_NE(term.enter_string().find("\x1b[?1049h"), std::string_view::npos);
    EXPECT_NE(term.enter_string().find("\x1b[?1006h"), std::string_view::npos);
    EXPECT_FALSE(pty.canonical());
    auto size = term.size();
    ASSERT_TRUE(size.has_value());
    EXPECT_EQ(size->cols, 91);
    EXPECT_EQ(size->rows, 33);
    EXPECT_FALSE(term.resized());
    ::raise(SIGWINCH);
    EXPECT_TRUE(term.resized());
    EXPECT_FALSE(term.resized());
    ASSERT_EQ(::write(pty.master, "\x1b[Cw", 4), 4);
    pollfd pfd{pty.slave, POLLIN, 0};
    ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
    auto ev = term.poll_input();
    ASSERT_EQ(ev.size(), 2u);
    EXPECT_EQ(ev[0].key, Key::Right);
    EXPECT_EQ(ev[1].ch, 'w');
    EXPECT_TRUE(term.poll_input().empty());
  }
  EXPECT_TRUE(pty.canonical());
  const std::string out = pty.read_master();
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
  EXPECT_NE(out.find("\x1b[?25h"), std::string::npos);
}

// Ctrl-C and Ctrl-Z raise their signals without throwing away what was written and not yet read
// by the terminal (NOFLSH): the tty had dropped the frames on their way, and the status requests
// ending them, whose answers the stop and the end of the demo then waited for in vain (a second,
// at --fps 0 in tmux, in 6 of 8 Ctrl-C).
TEST(Terminal, SignalKeysKeepTheOutputOnItsWay) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  Terminal term({.in_fd = pty.slave, .out_fd = pty.slave, .graceful_quit = true});
  EXPECT_EQ(pty.read_master(), term.enter_string());
  // More than the terminal side's line discipline holds (4 KB): the rest waits in the pty's
  // buffers, which the flush emptied, as when a terminal is slow to read a frame.
  // (Written without blocking: as much as the pty takes, the request last.)
  const int flags = ::fcntl(pty.slave, F_GETFL);
  ASSERT_EQ(::fcntl(pty.slave, F_SETFL, flags | O_NONBLOCK), 0);
  std::string frame;
  for (int k = 0; k < 16; ++k) {  // 8 KB: twice what the line discipline holds, far below the pty's buffers
    const std::string part(512, static_cast<char>('a' + k));
    const ssize_t w = ::write(pty.slave, part.data(), part.size());
    if (w > 0) frame.append(part, 0, static_cast<std::size_t>(w));
    if (w != static_cast<ssize_t>(part.size())) break;
  }
  const ssize_t w = ::write(pty.slave, "\x1b[5n", 4);
  if (w > 0) frame.append("\x1b[5n", static_cast<std::size_t>(w));
  ::fcntl(pty.slave, F_SETFL, flags);
  ASSERT_GT(frame.size(), 4096u);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(::write(pty.master, "\x03", 1), 1);  // Ctrl-C typed (this pty has no foreground group to signal)
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::string out = pty.read_master();
  EXPECT_EQ(out.size(), frame.size()) << "the signal key threw away what the terminal had not read yet";
  EXPECT_TRUE(out == frame);
}

// A burst of input larger than one call's events (a paste, or keys bunched up over a slow link) is
// returned over several calls, nothing dropped: the events past 128 of a read had been lost, the
// terminal's status answers among them.
TEST(Terminal, ABurstOfInputLosesNoEvent) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
  pty.read_master();
  std::string burst;
  for (int i = 0; i < 3000; ++i) burst += (i % 700 == 699) ? "\x1b[0n" : "n";
  ASSERT_EQ(::write(pty.master, burst.data(), burst.size()), static_cast<ssize_t>(burst.size()));
  int keys = 0, answers = 0, calls = 0;
  for (int idle = 0; idle < 20 && keys + answers < 3000; ++calls) {
    pollfd pfd{pty.slave, POLLIN, 0};
    ::poll(&pfd, 1, 50);
    const auto ev = term.poll_input();
    idle = ev.empty() ? idle + 1 : 0;
    EXPECT_LE(ev.size(), std::size_t(InputDecoder::kMaxEvents));
    for (const InputEvent& e : ev) {
      keys += e.key == Key::Char && e.ch == 'n';
      answers += e.key == Key::StatusReport;
    }
  }
  EXPECT_EQ(keys, 3000 - 4);
  EXPECT_EQ(answers, 4);
  EXPECT_GT(calls, 2);
}

// Held arrow keys arrive faster than they are read: 400 of them are 1,200 bytes, read 512 at a
// time, so reads end inside sequences, right after an ESC too. Every one is an arrow (an ESC at
// the end of a read had been the Escape key, and quit the demo); a lone ESC is Escape once nothing
// follows it.
TEST(Terminal, HeldArrowKeysAreNeverEscape) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
  pty.read_master();
  std::string burst;
  for (int i = 0; i < 400; ++i) burst += "\x1b[A";
  ASSERT_EQ(::write(pty.master, burst.data(), burst.size()), static_cast<ssize_t>(burst.size()));
  int ups = 0, escapes = 0;
  for (int idle = 0; idle < 10 && ups < 400;) {
    pollfd pfd{pty.slave, POLLIN, 0};
    ::poll(&pfd, 1, 50);
    const auto ev = term.poll_input();
    idle = ev.empty() ? idle + 1 : 0;
    for (const InputEvent& e : ev) {
      ups += e.key == Key::Up;
      escapes += e.key == Key::Escape;
    }
  }
  EXPECT_EQ(ups, 400);
  EXPECT_EQ(escapes, 0);
  ASSERT_EQ(::write(pty.master, "\x1b", 1), 1);
  std::vector<InputEvent> got;
  for (int tries = 0; tries < 20 && got.empty(); ++tries) {
    pollfd pfd{pty.slave, POLLIN, 0};
    ::poll(&pfd, 1, 50);
    const auto ev = term.poll_input();
    got.assign(ev.begin(), ev.end());
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].key, Key::Escape);
}

// Runs body in a child that owns a Terminal on the pty; returns the wait status.
template <class Body>
int in_child(Pty& pty, Body body, bool expect_stop = false) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    {
      Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
      body(term);
    }
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, expect_stop ? WUNTRACED : 0);
  return status;
}

TEST(Terminal, RestoresOnSigterm) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const int status = in_child(pty, [](Terminal&) { ::raise(SIGTERM); });
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_TRUE(pty.canonical());
  EXPECT_NE(pty.read_master().find("\x1b[?1049l"), std::string::npos);
}

TEST(Terminal, RestoresOnCrash) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  // raise() rather than a real fault, which the sanitizers would intercept first.
  int status = in_child(pty, [](Terminal&) { ::raise(SIGSEGV); });
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGSEGV);
  EXPECT_TRUE(pty.canonical());
  std::string out = pty.read_master();
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
  EXPECT_NE(out.find("\x1b[?25h"), std::string::npos);
  // An uncaught exception ends in std::terminate and abort().
  status = in_child(pty, [](Terminal&) { std::abort(); });
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGABRT);
  EXPECT_TRUE(pty.canonical());
  out = pty.read_master();
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
}

TEST(Terminal, RestoresOnExitWithoutDestructor) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const int status = in_child(pty, [](Terminal&) { std::exit(3); });
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_TRUE(pty.canonical());
  EXPECT_NE(pty.read_master().find("\x1b[?1049l"), std::string::npos);
}

TEST(Terminal, SuspendRestoresAndContinueReenters) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    bool repaint_once;
    {
      Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
      ::raise(SIGTSTP);
      repaint_once = term.needs_repaint() && !term.needs_repaint();
    }
    ::_exit(repaint_once ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(status));
  EXPECT_TRUE(pty.canonical());
  std::string out = pty.read_master();
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
  ::kill(pid, SIGCONT);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);  // the child saw needs_repaint() once
  out = pty.read_master();
  const std::size_t enter = out.find("\x1b[?1049h");
  ASSERT_NE(enter, std::string::npos);
  EXPECT_NE(out.find("\x1b[?1049l", enter), std::string::npos);  // and restored again at exit
}

// Ctrl-Z with frames' status requests unanswered reads their answers before it gives the terminal
// back: answers that came later went into the shell's input (over a slow ssh, "nn" before the next
// command). Here the answers come 150 ms after the stop was asked for; they must be gone from the
// pty's input when the process has stopped.
TEST(Terminal, SuspendReadsTheAnswersStillOnTheirWay) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    {
      Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
      Terminal::note_status_request_sent();
      Terminal::note_status_request_written();
      Terminal::note_status_answer_read();  // a terminal that answers (waited for a second, not 200 ms)
      for (int i = 0; i < 2; ++i) {
        Terminal::note_status_request_sent();
        Terminal::note_status_request_written();
      }
      // The request of a frame the stop cuts short is never written: its answer is not waited for
      // (the stop had waited its whole second for it, eating what was typed for the shell).
      Terminal::note_status_request_sent();
      ::raise(SIGTSTP);
    }
    ::_exit(0);
  }
  const auto start = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ASSERT_EQ(::write(pty.master, "\x1b[0n", 4), 4);
  ASSERT_EQ(::write(pty.master, "\x1b[0n", 4), 4);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(status));
  // Stopped once the two written requests had their answers, well before the second's limit.
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(900));
  // The stopped process read both answers while the input was still raw and unechoed: given back
  // (canonical, echoing), the terminal would have echoed them as "^[[0n", as it did to the shell.
  const std::string out = pty.read_master();
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
  EXPECT_EQ(out.find("[0n"), std::string::npos) << out;
  ::kill(pid, SIGCONT);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
}

// The frames' status requests as a Terminal counts them: one answered (so the terminal is one that
// answers, and a wait for answers lasts its full time), then `unanswered` written and not answered.
void note_requests(int unanswered) {
  Terminal::note_status_request_sent();
  Terminal::note_status_request_written();
  Terminal::note_status_answer_read();
  for (int i = 0; i < unanswered; ++i) {
    Terminal::note_status_request_sent();
    Terminal::note_status_request_written();
  }
}

// Forks a process that takes the pty's slave as its Terminal with `unanswered` status requests
// written and not answered (after one that was, so that it waits for them), tells the parent once
// it is in raw mode (entering it flushed the input), and stops itself (SIGTSTP, as Ctrl-Z would)
// as soon as input is queued; continued, it exits. Returns once the process is ready.
pid_t fork_suspending_terminal(Pty& pty, int unanswered) {
  int ready[2];
  if (::pipe(ready) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    {
      Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
      note_requests(unanswered);
      (void)!::write(ready[1], "r", 1);
      pollfd pfd{pty.slave, POLLIN, 0};
      ::poll(&pfd, 1, 5000);
      ::raise(SIGTSTP);
    }
    ::_exit(0);
  }
  char r = 0;
  if (pid < 0 || ::read(ready[0], &r, 1) != 1) r = 0;
  ::close(ready[0]);
  ::close(ready[1]);
  return r == 'r' ? pid : -1;
}

// Waits until the child `pid` has stopped; false if it ended instead.
bool wait_stopped(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, WUNTRACED) == pid && WIFSTOPPED(status);
}

// Continues the stopped child `pid` and waits for it to end; true if it exited.
bool continue_to_exit(pid_t pid) {
  ::kill(pid, SIGCONT);
  int status = 0;
  return ::waitpid(pid, &status, 0) == pid && WIFEXITED(status);
}

// The input left on the pty's slave for whoever reads it next (the shell, after a stop).
std::string input_left(const Pty& pty) {
  std::string left;
  for (;;) {
    pollfd pfd{pty.slave, POLLIN, 0};
    if (::poll(&pfd, 1, 100) <= 0) break;
    char buf[64];
    const ssize_t n = ::read(pty.slave, buf, sizeof buf);
    if (n <= 0) break;
    left.append(buf, std::size_t(n));
  }
  return left;
}

// What is typed once Ctrl-Z's answers are in is the shell's: the stop reads what was queued before
// it (keys for the demo) and then no more than the answers it waits for, and gives the terminal
// back without flushing the input. (It had read in blocks and flushed: the first keys of a command
// typed 50 ms after Ctrl-Z were lost in 1 of 10 stops.)
TEST(Terminal, SuspendLeavesWhatIsTypedAfterItForTheShell) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const pid_t pid = fork_suspending_terminal(pty, 1);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::write(pty.master, "\x1b[A", 3), 3);  // an arrow for the demo, typed before the stop
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  // The answer, and straight after it the shell's command, in one write.
  ASSERT_EQ(::write(pty.master, "\x1b[0nls\r", 7), 7);
  ASSERT_TRUE(wait_stopped(pid));
  EXPECT_TRUE(pty.canonical());
  EXPECT_EQ(input_left(pty), "ls\r");
  EXPECT_TRUE(continue_to_exit(pid));
}

// Keys queued when Ctrl-Z comes were typed for the demo: the stop reads them, even with no
// answer to wait for, so that they do not reach the shell (held arrows would page through its
// history). What is typed after the stop is the shell's.
TEST(Terminal, SuspendKeepsTheDemosKeysFromTheShell) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  const pid_t pid = fork_suspending_terminal(pty, 0);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::write(pty.master, "\x1b[A\x1b[A", 6), 6);
  ASSERT_TRUE(wait_stopped(pid));
  ASSERT_EQ(::write(pty.master, "ls\r", 3), 3);
  EXPECT_EQ(input_left(pty), "ls\n");  // (canonical again: the tty maps the CR)
  EXPECT_TRUE(continue_to_exit(pid));
}

// Keys typed while the program starts are its own: entering raw mode keeps them. (It had flushed
// them: over a slow ssh link, a q pressed within the first second of the demo was lost.) Typed in
// canonical mode, without a newline, they are readable once the line discipline is raw.
TEST(Terminal, KeysTypedBeforeItStartsAreRead) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  ASSERT_EQ(::write(pty.master, "q", 1), 1);
  pollfd pfd{pty.slave, POLLIN, 0};
  (void)::poll(&pfd, 1, 100);  // (canonical: not readable yet, but queued in the line)
  Terminal term({.in_fd = pty.slave, .out_fd = pty.slave});
  pfd = {pty.slave, POLLIN, 0};
  ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
  const auto ev = term.poll_input();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].key, Key::Char);
  EXPECT_EQ(ev[0].ch, 'q');
}

// The exit status of the child `pid` once it has ended; -1 if it did not exit (a signal ended it).
int exit_code(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

// Reads what the Terminal on the pty's slave writes until `needle` has come (5 s at most).
std::string read_master_until(Pty& pty, std::string_view needle) {
  std::string out;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (out.find(needle) == std::string::npos && std::chrono::steady_clock::now() < give_up) {
    pollfd pfd{pty.master, POLLIN, 0};
    if (::poll(&pfd, 1, 50) <= 0) continue;
    char buf[4096];
    const ssize_t n = ::read(pty.master, buf, sizeof buf);
    if (n > 0) out.append(buf, std::size_t(n));
  }
  return out;
}

// Forks a process that takes the pty's slave as its Terminal (with the mouse), with one status
// request answered and `unanswered` written and not, tells the parent when it is ready, and gives
// the terminal back with Terminal::give_back(wait_ms). It exits 0 if give_back kept the input, 1
// if not. With `cut_answer`, it first reads input until an answer's first bytes are all it holds
// (the last read of a frame loop cut the answer).
pid_t fork_giving_back(Pty& pty, int unanswered, int wait_ms, bool cut_answer = false) {
  int ready[2];
  if (::pipe(ready) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    Terminal term({.in_fd = pty.slave, .out_fd = pty.slave, .mouse = true});
    note_requests(unanswered);
    (void)!::write(ready[1], "r", 1);
    if (cut_answer) {
      pollfd pfd{pty.slave, POLLIN, 0};
      if (::poll(&pfd, 1, 5000) != 1 || !term.poll_input().empty()) ::_exit(2);
      (void)!::write(ready[1], "c", 1);
    }
    ::_exit(term.give_back(std::chrono::milliseconds(wait_ms)) ? 0 : 1);
  }
  char r = 0;
  if (pid < 0 || ::read(ready[0], &r, 1) != 1) r = 0;
  if (cut_answer) {
    // The answer's first three bytes, read as a sequence not yet complete.
    if (r != 'r' || ::write(pty.master, "\x1b[0", 3) != 3 || ::read(ready[0], &r, 1) != 1 || r != 'c') r = 0;
    else r = 'r';
  }
  ::close(ready[0]);
  ::close(ready[1]);
  return r == 'r' ? pid : -1;
}

// A child giving the pty's slave back (fork_giving_back), timed from its start.
class GiveBack : public ::testing::Test {
 protected:
  void start(int unanswered, int wait_ms, bool cut_answer = false) {
    ASSERT_GE(pty.slave, 0);
    started = std::chrono::steady_clock::now();
    pid = fork_giving_back(pty, unanswered, wait_ms, cut_answer);
    ASSERT_GT(pid, 0);
  }
  // What the child wrote up to its fence (its status request); "" if none came.
  std::string fence_written() {
    const std::string out = read_master_until(pty, "\x1b[5n");
    return out.find("\x1b[5n") == std::string::npos ? "" : out;
  }
  std::chrono::steady_clock::duration elapsed() const { return std::chrono::steady_clock::now() - started; }

  Pty pty;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point started;
};

// What is typed once the run has ended is the shell's. The end turns the mouse reports off, asks
// for one more status report (the fence) and reads, no further than the fence's answer, the answers
// still on their way and whatever came among them: a mouse report and a key sent before the
// terminal took the fence are dropped, and the command typed after it stays queued for the shell.
// (The end had flushed the input, and with it everything typed during its wait for the answers.)
TEST_F(GiveBack, LeavesWhatIsTypedAfterTheEndForTheShell) {
  ASSERT_NO_FATAL_FAILURE(start(2, 5000));
  const std::string out = fence_written();
  ASSERT_FALSE(out.empty()) << "no fence was written";
  const std::size_t fence = out.rfind("\x1b[5n");
  const std::size_t mouse_off = out.rfind("\x1b[?1002l", fence);
  EXPECT_NE(mouse_off, std::string::npos) << "the mouse reports were not turned off before the fence";
  // Two frames' answers, a drag and a key in flight, the fence's answer, then the shell's command.
  const std::string in = std::string("\x1b[0n\x1b[<32;5;5Mx\x1b[0n") + "\x1b[0n" + "ls\r";
  ASSERT_EQ(::write(pty.master, in.data(), in.size()), ssize_t(in.size()));
  EXPECT_EQ(exit_code(pid), 0) << "give_back did not see the fence's answer";
  EXPECT_TRUE(pty.canonical());
  EXPECT_EQ(input_left(pty), "ls\r");
}

// Without the fence's answer in time nothing says where the answers end: the input is flushed, as
// restore() does, once `wait` is over.
TEST_F(GiveBack, WithoutTheFencesAnswerFlushesTheInput) {
  ASSERT_NO_FATAL_FAILURE(start(1, 300));
  ASSERT_FALSE(fence_written().empty());
  ASSERT_EQ(::write(pty.master, "\x1b[0nls\r", 7), 7);  // the frame's answer only
  EXPECT_EQ(exit_code(pid), 1);
  EXPECT_GE(elapsed(), std::chrono::milliseconds(300));
  EXPECT_TRUE(pty.canonical());
  EXPECT_EQ(input_left(pty), "");
}

// With no answer owed there is nothing to wait for: no fence (it would add a round trip to the
// end), and the terminal is given back at once, as restore() does.
TEST_F(GiveBack, WithNoAnswerOwedEndsAtOnce) {
  ASSERT_NO_FATAL_FAILURE(start(0, 3000));
  EXPECT_EQ(exit_code(pid), 1);
  EXPECT_LT(elapsed(), std::chrono::milliseconds(1000));
  const std::string out = pty.read_master();
  EXPECT_EQ(out.find("\x1b[5n"), std::string::npos);
  EXPECT_NE(out.find("\x1b[?1049l"), std::string::npos);
  EXPECT_TRUE(pty.canonical());
}

// An answer whose first bytes the last read took (the decoder holds them, waiting for the rest) is
// counted with them: counted whole from what follows, it would have eaten the fence's answer and
// then the shell's command, and waited until `wait` was over.
TEST_F(GiveBack, CountsAnAnswerCutByTheLastRead) {
  ASSERT_NO_FATAL_FAILURE(start(1, 3000, true));
  ASSERT_FALSE(fence_written().empty());
  ASSERT_EQ(::write(pty.master, "n\x1b[0nls\r", 8), 8);
  EXPECT_EQ(exit_code(pid), 0);
  EXPECT_LT(elapsed(), std::chrono::milliseconds(2500));
  EXPECT_EQ(input_left(pty), "ls\r");
}

}  // namespace
}  // namespace tr
