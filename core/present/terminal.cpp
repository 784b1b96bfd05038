#include "present/terminal.h"

#include <poll.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/syscall.h>
#include <time.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace tr {

// ---------------------------------------------------------------------------------------------
// Environment

TerminalEnv terminal_env_from(const char* colorterm, const char* term, const char* no_color) {
  TerminalEnv env;
  if (colorterm) {
    const std::string_view c(colorterm);
    env.truecolor = c == "truecolor" || c == "24bit";
  }
  env.no_color = no_color && no_color[0] != '\0';
  env.dumb = !term || term[0] == '\0' || std::string_view(term) == "dumb";
  return env;
}

TerminalEnv detect_terminal_env() {
  return terminal_env_from(std::getenv("COLORTERM"), std::getenv("TERM"), std::getenv("NO_COLOR"));
}

LocaleCharset locale_charset_from(const char* lc_all, const char* lc_ctype, const char* lang) {
  LocaleCharset c;
  const std::pair<const char*, const char*> order[] = {{"LC_ALL", lc_all}, {"LC_CTYPE", lc_ctype}, {"LANG", lang}};
  for (const auto& [name, value] : order) {
    if (!value || value[0] == '\0') continue;
    c.variable = name;
    c.value = value;
    break;
  }
  std::string lower = c.value;
  for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  c.utf8 = lower.find("utf-8") != std::string::npos || lower.find("utf8") != std::string::npos;
  return c;
}

LocaleCharset detect_locale_charset() {
  return locale_charset_from(std::getenv("LC_ALL"), std::getenv("LC_CTYPE"), std::getenv("LANG"));
}

// ---------------------------------------------------------------------------------------------
// Input

namespace {

constexpr char kEsc = '\x1b';

bool parse_mouse_params(const char* p, const char* end, int v[3]) {
  int k = 0;
  v[0] = v[1] = v[2] = 0;
  for (; p < end; ++p) {
    if (*p == ';') {
      if (++k > 2) return false;
    } else if (*p >= '0' && *p <= '9') {
      if (v[k] < 100000) v[k] = v[k] * 10 + (*p - '0');
    } else {
      return false;
    }
  }
  return k == 2;
}

}  // namespace

std::size_t InputDecoder::decode_one(const char* d, std::size_t n, InputEvent* out, int& count,
                                     int max) {
  auto emit = [&](const InputEvent& e) {
    if (count < max) out[count++] = e;
  };
  const unsigned char b = static_cast<unsigned char>(d[0]);
  if (b != static_cast<unsigned char>(kEsc)) {
    if (b >= 0x20 && b < 0x7f) {
      emit({Key::Char, char(b)});
    } else if (b >= 1 && b <= 26) {
      emit({Key::Ctrl, char('a' + b - 1)});
    }  // DEL and non-ASCII bytes mean nothing to the viewer
    return 1;
  }
  // A lone ESC waits: it is the Escape key only if nothing follows it soon (finish_escape). Taken as
  // Escape at the end of a read, the first byte of an arrow cut by the read's 512-byte boundary
  // had quit the demo in a burst of held keys.
  if (n == 1) return 0;
  if (d[1] == 'O') {  // SS3: arrows when the application cursor mode (DECCKM) is on
    if (n < 3) return 0;
    switch (d[2]) {
      case 'A': emit({Key::Up}); break;
      case 'B': emit({Key::Down}); break;
      case 'C': emit({Key::Right}); break;
      case 'D': emit({Key::Left}); break;
      default: break;
    }
    return 3;
  }
  if (d[1] != '[') {
    // Alt+key is ESC and the key: nothing the viewer uses (it had quit as Escape). ESC and then
    // anything else (another ESC, a control key): the first ESC was the Escape key.
    const unsigned char next = static_cast<unsigned char>(d[1]);
    if (next >= 0x20 && next < 0x7f) return 2;
    emit({Key::Escape});
    return 1;
  }
  std::size_t i = 2;
  while (i < n && static_cast<unsigned char>(d[i]) >= 0x20 && static_cast<unsigned char>(d[i]) < 0x40) ++i;
  if (i == n) return n - 2 > 48 ? n : 0;  // incomplete (or garbage too long to be a sequence)
  const char final = d[i];
  if (final < 0x40 || final > 0x7e) return i;  // broken sequence: drop it, decode what follows
  switch (final) {
    case 'A': emit({Key::Up}); break;
    case 'B': emit({Key::Down}); break;
    case 'C': emit({Key::Right}); break;
    case 'D': emit({Key::Left}); break;
    case 'M':
    case 'm': {
      int v[3];
      if (d[2] != '<' || !parse_mouse_params(d + 3, d + i, v)) break;
      const int buttons = v[0], col = v[1], row = v[2];
      if (buttons & 64) {
        if ((buttons & 3) == 0) emit({Key::WheelUp});
        if ((buttons & 3) == 1) emit({Key::WheelDown});
      } else if (final == 'm') {
        dragging_ = false;
      } else if (buttons & 32) {
        if ((buttons & 3) == 3) break;  // motion with no button (mode 1003 only)
        if (dragging_) {
          InputEvent e{Key::Drag};
          e.button = buttons & 3;
          e.dx = col - drag_col_;
          e.dy = row - drag_row_;
          if (e.dx || e.dy) emit(e);
        }
        dragging_ = true;
        drag_col_ = col;
        drag_row_ = row;
      } else {
        dragging_ = true;
        drag_col_ = col;
        drag_row_ = row;
      }
      break;
    }
    case 'n':  // ESC[0n, the answer to a device status request (ConsolePresenter::Options::status_requests)
      if (i == 3 && d[2] == '0') emit({Key::StatusReport});
      break;
    default: break;  // other keys (Home, F-keys...) and replies are skipped
  }
  return i + 1;
}

bool InputDecoder::holds_escape() const { return carry_len_ == 1 && carry_[0] == kEsc; }

int InputDecoder::finish_escape(InputEvent* out, int max) {
  if (!holds_escape() || max < 1) return 0;
  carry_len_ = 0;
  out[0] = {Key::Escape};
  return 1;
}

int InputDecoder::decode(const char* data, std::size_t n, InputEvent* out, int max) {
  int count = 0;
  std::size_t pos = 0;
  // Finish a sequence cut off by the previous read, one byte at a time.
  while (carry_len_ > 0 && pos < n) {
    carry_[carry_len_++] = data[pos++];
    const std::size_t used = decode_one(carry_, carry_len_, out, count, max);
    if (used == carry_len_) {
      carry_len_ = 0;
    } else if (used > 0) {  // a broken sequence: decode the rest of the carried bytes normally
      // (What is left of it that is itself incomplete, such as a lone ESC, stays carried.)
      std::size_t k = used;
      while (k < carry_len_) {
        const std::size_t u = decode_one(carry_ + k, carry_len_ - k, out, count, max);
        if (u == 0) break;
        k += u;
      }
      std::memmove(carry_, carry_ + k, carry_len_ - k);
      carry_len_ -= k;
    } else if (carry_len_ == kMaxCarry) {
      carry_len_ = 0;
    }
  }
  while (pos < n) {
    const std::size_t used = decode_one(data + pos, n - pos, out, count, max);
    if (used == 0) {
      const std::size_t rest = n - pos;
      if (rest < kMaxCarry) {
        std::memcpy(carry_, data + pos, rest);
        carry_len_ = rest;
      }
      break;
    }
    pos += used;
  }
  return count;
}

// ---------------------------------------------------------------------------------------------
// Terminal ownership and signals

namespace {

// Everything the signal handlers touch: written before the handlers are installed, read-only
// afterwards except for the flags.
struct SignalState {
  int in_fd = 0, out_fd = 1;
  bool have_termios = false;
  termios saved{}, raw{};
  char enter[128];
  std::size_t enter_len = 0;
  char restore[160];
  std::size_t restore_len = 0;
  bool graceful_quit = false;
  // Atomics, not volatile sig_atomic_t: a signal may be delivered to any thread (a render
  // worker, the present thread), so the flags are shared between threads as well as between a
  // handler and the code it interrupted. Lock-free atomics are async-signal-safe.
  std::atomic<int> active{0};
  std::atomic<int> resized{0};
  std::atomic<int> repaint{0};
  std::atomic<int> quit{0};
  std::atomic<int> unanswered{0};  // status requests sent and not answered (Terminal::note_*)
  // Of those, the ones whose frame is not yet written whole: no answer can come for them (a stop
  // had waited a second for the request of the frame it cut, eating what was typed meanwhile).
  std::atomic<int> unwritten{0};
  std::atomic<int> answering{0};   // an answer has been read: the terminal answers them
  std::atomic<int> answer_wait_ms{1000};  // how long a stop waits for answers (note_answer_wait)
  std::atomic<int> stopping{0};    // on_stop_signal is stopping the process or taking the terminal back
};
static_assert(std::atomic<int>::is_always_lock_free, "signal handlers need lock-free flags");
SignalState g_state;
bool g_atexit_registered = false;

// Every signal whose default action ends the process (SIGKILL aside) restores the terminal first:
// a stray SIGUSR1 or SIGALRM had left it raw, in the alternate screen, with the cursor hidden.
constexpr int kDeathSignals[] = {SIGINT,  SIGTERM, SIGHUP,  SIGQUIT, SIGSEGV,   SIGBUS,  SIGFPE,    SIGILL,
                                 SIGABRT, SIGUSR1, SIGUSR2, SIGALRM, SIGTRAP,   SIGXCPU, SIGXFSZ,   SIGSYS,
                                 SIGVTALRM, SIGPROF, SIGPWR, SIGSTKFLT};
constexpr int kHandledSignals[] = {SIGINT,  SIGTERM, SIGHUP,  SIGQUIT,   SIGSEGV, SIGBUS,  SIGFPE,    SIGILL,
                                   SIGABRT, SIGUSR1, SIGUSR2, SIGALRM,   SIGTRAP, SIGXCPU, SIGXFSZ,   SIGSYS,
                                   SIGVTALRM, SIGPROF, SIGPWR, SIGSTKFLT, SIGTSTP, SIGCONT, SIGWINCH, SIGPIPE};
constexpr int kNumHandled = sizeof(kHandledSignals) / sizeof(kHandledSignals[0]);
struct sigaction g_previous[kNumHandled];

// Room to run a handler after a stack overflow.
alignas(16) char g_alt_stack[64 * 1024];
stack_t g_previous_alt_stack;
bool g_have_alt_stack = false;

void write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w > 0) {
      p += w;
      n -= std::size_t(w);
    } else if (!(w < 0 && errno == EINTR)) {
      return;  // nothing more can be done from here (EAGAIN on a non-blocking fd included)
    }
  }
}

// The output gate (see terminal_write): 0 = free, a thread id = that thread is writing or a handler
// on it holds the gate, kGateClosed = shut for good.
constexpr int kGateClosed = -1;
std::atomic<int> g_gate{0};
static_assert(std::atomic<int>::is_always_lock_free, "signal handlers take the gate");

int current_tid() { return static_cast<int>(::syscall(SYS_gettid)); }  // async-signal-safe

int64_t monotonic_ns() {  // clock_gettime is async-signal-safe
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// From a signal handler (or restore()): waits (at most 200 ms: a write to a terminal that stopped
// reading may block) while another thread is inside write(), then sets the gate to `hold`. Returns
// what put_gate() must put back: this thread's id when the handler interrupted this thread's own
// write, kGateClosed when it was shut (it stays shut), else 0.
int take_gate(int hold) {
  const int me = current_tid();
  const int64_t give_up = monotonic_ns() + 200 * 1000000;
  for (;;) {
    int cur = g_gate.load();
    if (cur == kGateClosed) return cur;
    if (cur == 0 || cur == me || monotonic_ns() > give_up) {
      // (After the timeout the writer's own release fails, as the gate no longer holds its id.)
      if (g_gate.compare_exchange_weak(cur, hold)) return cur == me ? me : 0;
    }
  }
}

void put_gate(int previous) {
  if (previous != kGateClosed) g_gate.store(previous);
}

// `when` TCSAFLUSH drops the input not read yet (keys and mouse reports meant for the demo, which
// would otherwise be typed into the shell); the stop and Terminal::give_back pass TCSADRAIN,
// having read what was meant for the demo itself (drain_answers).
void restore_now(int when = TCSAFLUSH) {
  write_all(g_state.out_fd, g_state.restore, g_state.restore_len);
  if (g_state.have_termios) ::tcsetattr(g_state.in_fd, when, &g_state.saved);
}

// Raw mode without flushing the input: what was typed while the program started (or, after a
// stop, between fg and the continue) is for it. (TCSAFLUSH had dropped it: over a slow ssh link,
// a q pressed in the first second was lost.)
void enter_now() {
  if (g_state.have_termios) ::tcsetattr(g_state.in_fd, TCSADRAIN, &g_state.raw);
  write_all(g_state.out_fd, g_state.enter, g_state.enter_len);
}

void on_death_signal(int sig) {
  const int saved_errno = errno;
  if (g_state.graceful_quit && (sig == SIGINT || sig == SIGTERM || sig == SIGHUP)) {
    g_state.quit = sig;
    errno = saved_errno;
    return;
  }
  take_gate(kGateClosed);  // no frame output after this point
  if (g_state.active.exchange(0)) restore_now();
  // SA_RESETHAND made the action the default again; the signal is blocked while this handler
  // runs, so it is delivered (and kills) as soon as the handler returns. A hardware fault
  // instead faults again on return, now with the default action.
  ::raise(sig);
  errno = saved_errno;
}

// One fewer status request unanswered, never below none.
void count_answer() {
  int n = g_state.unanswered.load();
  while (n > 0 && !g_state.unanswered.compare_exchange_weak(n, n - 1)) {
  }
}

// Reads input, and drops it, until the status requests written and still unanswered have their
// answers, or until `give_up` (monotonic_ns): answers that came after the terminal is given back
// would be typed into the shell. The input is raw and unechoed until then. With `read_queued`, what
// was queued when it was called is read too (for a stop: keys typed for the demo, as the tty raises
// SIGTSTP as the Ctrl-Z comes in). After that it reads no more at a time than the answers owed, so
// what is typed for the shell once the last answer is in stays queued for it (the caller gives the
// terminal back with TCSADRAIN). Of a command typed 50 ms after Ctrl-Z, the first keys had been
// lost in 1 of 10 stops. Returns whether every answer came. `matched` bytes of an answer's start
// were read already. ioctl, poll, read and clock_gettime are async-signal-safe (ioctl as the
// system call it is here).
constexpr std::string_view kAnswer = "\x1b[0n";
constexpr int kAnswerBytes = 4;

bool drain_answers(int64_t give_up, bool read_queued, int matched = 0) {
  // (matched: bytes of kAnswer read so far)
  int typed_before = 0;  // bytes queued when the drain began
  if (read_queued && ::ioctl(g_state.in_fd, FIONREAD, &typed_before) < 0) typed_before = 0;
  char buf[256];
  for (;;) {
    const int owed = (g_state.unanswered.load() - g_state.unwritten.load()) * kAnswerBytes - matched;
    const int want = std::min(static_cast<int>(sizeof buf), std::max(typed_before, owed));
    if (want <= 0) return owed <= 0;
    const int64_t left_ms = (give_up - monotonic_ns()) / 1000000;
    if (left_ms <= 0) break;
    pollfd pfd{g_state.in_fd, POLLIN, 0};
    const int r = ::poll(&pfd, 1, int(left_ms));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0 || !(pfd.revents & POLLIN)) break;  // (a hangup: nothing more will come)
    const ssize_t n = ::read(g_state.in_fd, buf, static_cast<std::size_t>(want));
    if (n <= 0) {
      if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      break;
    }
    typed_before = std::max(0, typed_before - static_cast<int>(n));
    for (ssize_t i = 0; i < n; ++i) {
      matched = buf[i] == kAnswer[matched] ? matched + 1 : buf[i] == kAnswer[0] ? 1 : 0;
      if (matched == kAnswerBytes) {
        matched = 0;
        count_answer();
      }
    }
  }
  return (g_state.unanswered.load() - g_state.unwritten.load()) <= 0;
}

void on_stop_signal(int) {
  const int saved_errno = errno;
  const int previous = take_gate(current_tid());  // held until the terminal is taken again
  g_state.stopping = 1;
  const bool active = g_state.active;
  if (active) {
    // (A second at most for a terminal that answers, the reader's round trips if it said; 200 ms
    // for one that has not answered yet, which may never.)
    const int wait_ms = g_state.answering ? g_state.answer_wait_ms.load() : 200;
    drain_answers(monotonic_ns() + wait_ms * 1000000LL, true);
    restore_now(TCSADRAIN);
  }
  ::raise(SIGSTOP);  // SIGSTOP cannot be ignored, even in an orphaned process group
  // Continued. The terminal is taken again before the gate opens: the rest of a frame the stop cut
  // short goes out when its writer has the gate back, and must land on the alternate screen (the
  // repaint redraws it), not on the shell's. (Left to on_continue, which may run on another thread
  // after the gate opened, it had come after such a rest, and fg showed frame debris.)
  g_state.unanswered = 0;  // what was not answered before the stop is not waited for again
  g_state.unwritten = 0;
  if (active && g_state.active) {
    enter_now();
    g_state.repaint = 1;
  }
  g_state.stopping = 0;
  put_gate(previous);
  errno = saved_errno;
}

// A continue after a stop that was not the handler's own (SIGSTOP from outside, which left the
// terminal as it was, or a continue while running): the screen may have been disturbed.
void on_continue(int) {
  const int saved_errno = errno;
  if (g_state.stopping) {  // the stop handler takes the terminal back itself
    errno = saved_errno;
    return;
  }
  g_state.unanswered = 0;
  g_state.unwritten = 0;
  if (g_state.active) {
    const int previous = take_gate(current_tid());
    enter_now();
    put_gate(previous);
    g_state.repaint = 1;
  }
  errno = saved_errno;
}

void on_resize(int) { g_state.resized = 1; }

void restore_at_exit() {
  if (!g_state.active) return;
  take_gate(kGateClosed);  // a thread still presenting at exit must not write after the restore
  if (g_state.active.exchange(0)) restore_now();
}

void install_handlers() {
  for (int i = 0; i < kNumHandled; ++i) {
    const int sig = kHandledSignals[i];
    struct sigaction sa {};
    sigemptyset(&sa.sa_mask);
    bool death = false;
    for (int d : kDeathSignals) death |= d == sig;
    if (death) {
      // A signal the program ignores (main ignores SIGXFSZ, so that a write past the file size
      // limit fails with EFBIG) stays ignored.
      struct sigaction now {};
      if (::sigaction(sig, nullptr, &now) == 0 && now.sa_handler == SIG_IGN) {
        g_previous[i] = now;
        continue;
      }
      sa.sa_handler = on_death_signal;
      sa.sa_flags = SA_RESETHAND | SA_ONSTACK;
      // A second fatal signal while restoring would interrupt the restore string.
      for (int d : kDeathSignals) sigaddset(&sa.sa_mask, d);
      if (g_state.graceful_quit && (sig == SIGINT || sig == SIGTERM || sig == SIGHUP)) sa.sa_flags = SA_RESTART;
    } else if (sig == SIGTSTP) {
      sa.sa_handler = on_stop_signal;
      sa.sa_flags = SA_RESTART;
    } else if (sig == SIGCONT) {
      sa.sa_handler = on_continue;
      sa.sa_flags = SA_RESTART;
    } else if (sig == SIGWINCH) {
      sa.sa_handler = on_resize;
      sa.sa_flags = SA_RESTART;
    } else {  // SIGPIPE
      sa.sa_handler = SIG_IGN;
    }
    ::sigaction(sig, &sa, &g_previous[i]);
  }
}

void uninstall_handlers() {
  for (int i = 0; i < kNumHandled; ++i) ::sigaction(kHandledSignals[i], &g_previous[i], nullptr);
}

void copy_into(char* dst, std::size_t cap, std::size_t& len, const std::string& s) {
  if (s.size() > cap) throw std::logic_error("terminal escape string too long");
  std::memcpy(dst, s.data(), s.size());
  len = s.size();
}

}  // namespace

bool Terminal::is_terminal(int fd) { return ::isatty(fd) == 1; }

void Terminal::note_status_request_sent() {
  g_state.unwritten.fetch_add(1);
  g_state.unanswered.fetch_add(1);
}
void Terminal::note_status_request_written() {
  int n = g_state.unwritten.load();
  while (n > 0 && !g_state.unwritten.compare_exchange_weak(n, n - 1)) {
  }
}
void Terminal::note_status_request_withdrawn() {
  note_status_request_written();
  count_answer();
}
void Terminal::note_answer_wait(int ms) { g_state.answer_wait_ms = std::clamp(ms, 1, 1000); }
void Terminal::note_status_answer_read() {
  g_state.answering = 1;
  count_answer();
}

std::optional<TerminalSize> Terminal::size_of(int fd) {
  winsize ws{};
  if (::ioctl(fd, TIOCGWINSZ, &ws) != 0 || ws.ws_col == 0 || ws.ws_row == 0) return std::nullopt;
  return TerminalSize{ws.ws_col, ws.ws_row};
}

long terminal_write(int fd, const void* data, std::size_t n) {
  thread_local const int me = current_tid();
  for (;;) {
    int cur = 0;
    if (g_gate.compare_exchange_weak(cur, me)) break;
    if (cur == kGateClosed) {
      errno = EPIPE;
      return -1;
    }
    // A handler on another thread holds the gate for a moment (or the process is being stopped).
  }
  const ssize_t w = ::write(fd, data, n);
  const int saved_errno = errno;
  int expected = me;
  g_gate.compare_exchange_strong(expected, 0);  // unless a fatal signal's handler shut it meanwhile
  errno = saved_errno;
  return static_cast<long>(w);
}

std::optional<TerminalSize> Terminal::size() const {
  if (auto s = size_of(options_.out_fd)) return s;
  return size_of(options_.in_fd);
}

Terminal::Terminal(const Options& options) : options_(options) {
  if (g_state.active) throw std::runtime_error("terminal: another Terminal is already active");
  enter_ = "\x1b[?1049h\x1b[?25l";
  // CAN first: it aborts an escape sequence a signal may have cut in half.
  restore_ = "\x18\x1b[0m\x1b[?2026l";
  if (options.mouse) {
    enter_ += "\x1b[?1002h\x1b[?1006h";
    restore_ += "\x1b[?1006l\x1b[?1002l";
  }
  restore_ += "\x1b[?25h\x1b[?1049l";

  g_state.in_fd = options.in_fd;
  g_state.out_fd = options.out_fd;
  g_state.graceful_quit = options.graceful_quit;
  g_state.resized = 0;
  g_state.repaint = 0;
  g_state.quit = 0;
  g_gate.store(0);
  copy_into(g_state.enter, sizeof(g_state.enter), g_state.enter_len, enter_);
  copy_into(g_state.restore, sizeof(g_state.restore), g_state.restore_len, restore_);
  g_state.have_termios = ::isatty(options.in_fd) && ::tcgetattr(options.in_fd, &g_state.saved) == 0;
  if (g_state.have_termios) {
    termios raw = g_state.saved;
    // cfmakeraw, except ISIG: Ctrl-C and Ctrl-Z keep raising signals, whose handlers restore. And
    // NOFLSH: raising them, the tty would otherwise throw away the output not yet read by the
    // terminal, and with it the status requests that end the frames, whose answers the stop and
    // the end then waited for in vain (a second at --fps 0 in tmux, in 6 of 8 Ctrl-C), eating what
    // was typed meanwhile.
    raw.c_iflag &= ~tcflag_t(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON);
    raw.c_oflag &= ~tcflag_t(OPOST);
    raw.c_lflag &= ~tcflag_t(ECHO | ECHONL | ICANON | IEXTEN);
    raw.c_lflag |= NOFLSH;
    raw.c_cflag &= ~tcflag_t(CSIZE | PARENB);
    raw.c_cflag |= CS8;
    raw.c_cc[VMIN] = 1;
    raw.c_cc[VTIME] = 0;
    g_state.raw = raw;
  }

  stack_t ss{};
  ss.ss_sp = g_alt_stack;
  ss.ss_size = sizeof(g_alt_stack);
  g_have_alt_stack = ::sigaltstack(&ss, &g_previous_alt_stack) == 0;
  if (!g_atexit_registered) {
    std::atexit(restore_at_exit);
    g_atexit_registered = true;
  }
  install_handlers();
  g_state.active = 1;
  active_ = true;
  enter_now();
}

Terminal::~Terminal() { restore(); }

void Terminal::restore() { restore_with(TCSAFLUSH); }

void Terminal::restore_with(int when) {
  if (!active_) return;
  active_ = false;
  const int previous = take_gate(current_tid());
  if (g_state.active.exchange(0)) restore_now(when);
  put_gate(previous);
  uninstall_handlers();
  if (g_have_alt_stack) {
    ::sigaltstack(&g_previous_alt_stack, nullptr);
    g_have_alt_stack = false;
  }
}

bool Terminal::give_back(std::chrono::milliseconds wait) {
  if (!active_) return false;
  const int64_t give_up = monotonic_ns() + std::max<int64_t>(0, wait.count()) * 1000000;
  // An answer's start, read by the last poll_input and kept by its decoder, is counted.
  const std::string_view carried = decoder_.carried();
  const int matched = kAnswer.starts_with(carried) && carried.size() < kAnswer.size() ? int(carried.size()) : 0;
  bool fenced = false;
  const bool owed = g_state.unanswered.load() - g_state.unwritten.load() > 0;
  if (owed && g_state.answering && g_state.have_termios) {
    // The fence: mouse reports off, then one more status request. The terminal answers in order,
    // so once its answer is read no mouse report nor answer can follow, and whatever comes after
    // it was typed for the shell. Its answer comes straight after the last frame's. (With no
    // answer owed there is no wait to shorten, and a fence would add a round trip to the end.)
    std::string fence = options_.mouse ? "\x1b[?1006l\x1b[?1002l" : "";
    fence += "\x1b[5n";
    note_status_request_sent();
    std::size_t done = 0;
    while (done < fence.size()) {
      const long w = terminal_write(options_.out_fd, fence.data() + done, fence.size() - done);
      if (w > 0) {
        done += std::size_t(w);
        continue;
      }
      if (w < 0 && errno == EINTR) continue;
      const int64_t left_ms = (give_up - monotonic_ns()) / 1000000;
      pollfd pfd{options_.out_fd, POLLOUT, 0};
      if (!(w < 0 && errno == EAGAIN) || left_ms <= 0 || ::poll(&pfd, 1, int(left_ms)) <= 0) break;
    }
    if (done == fence.size()) {
      note_status_request_written();
      fenced = drain_answers(give_up, false, matched);
    } else {
      // (Cut short, the request may or may not have gone: nothing after it can be trusted.)
      note_status_request_withdrawn();
    }
  } else {
    drain_answers(give_up, false, matched);
  }
  restore_with(fenced ? TCSADRAIN : TCSAFLUSH);
  return fenced;
}

std::span<const InputEvent> Terminal::poll_input() {
  int count = 0;
  char buf[512];
  for (;;) {
    // A read is taken only as large as its events are sure to fit (a byte makes at most one, and a
    // broken sequence carried from the read before at most one a byte): what does not fit waits in
    // the terminal's queue for the next call. (Reads of 512 bytes into 128 events had dropped the
    // events past 128, the status answers among them: the demo then waited a second for each.)
    const int room = InputDecoder::kMaxEvents - count - static_cast<int>(InputDecoder::kMaxCarry);
    if (room <= 0) break;
    pollfd pfd{options_.in_fd, POLLIN, 0};
    if (::poll(&pfd, 1, 0) <= 0 || !(pfd.revents & POLLIN)) {
      // A lone ESC last: the rest of its sequence is nearly always queued already (it was cut by a
      // read's size); if nothing comes within kEscapeWaitMs, it was the Escape key.
      if (!decoder_.holds_escape()) break;
      if (::poll(&pfd, 1, kEscapeWaitMs) > 0 && (pfd.revents & POLLIN)) continue;
      count += decoder_.finish_escape(events_ + count, InputDecoder::kMaxEvents - count);
      break;
    }
    const ssize_t n = ::read(options_.in_fd, buf, std::min(sizeof(buf), static_cast<std::size_t>(room)));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    count += decoder_.decode(buf, std::size_t(n), events_ + count, InputDecoder::kMaxEvents - count);
  }
  return {events_, std::size_t(count)};
}

bool Terminal::resized() {
  return g_state.resized.exchange(0) != 0;
}

bool Terminal::needs_repaint() {
  return g_state.repaint.exchange(0) != 0;
}

bool Terminal::quit_requested() const { return g_state.quit != 0; }
int Terminal::quit_signal() const { return g_state.quit; }

}  // namespace tr
