#pragma once
// Owns the terminal while the viewer runs and always gives it back.
//
// Entering: alternate screen, hidden cursor, raw input (no echo, no line editing, but ISIG kept
// so that Ctrl-C and Ctrl-Z still raise SIGINT and SIGTSTP), optional SGR mouse reporting.
// Leaving, on every path: the destructor or restore(), exit() (atexit), std::terminate (via
// SIGABRT), SIGINT/SIGTERM/SIGHUP/SIGQUIT, and the crash signals SEGV/BUS/FPE/ILL/ABRT. The
// signal handlers write a precomputed restore string and the saved termios (write() and
// tcsetattr() are async-signal-safe) and then re-raise with the default action. SIGTSTP reads
// the answers to status requests still on their way (note_status_request_sent), restores and
// stops; SIGCONT re-enters and asks for a full repaint. SIGWINCH sets a flag. SIGPIPE is ignored,
// so a vanished reader shows up as EPIPE from write().
//
// One Terminal may be active per process (the signal handlers share one static state).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace tr {

// What the environment says about the terminal, without sending it any query (queries can hang
// on terminals that do not answer).
struct TerminalEnv {
  bool truecolor = false;  // COLORTERM is "truecolor" or "24bit"
  bool no_color = false;   // NO_COLOR is set and not empty
  bool dumb = false;       // TERM is unset, empty or "dumb"
};
TerminalEnv terminal_env_from(const char* colorterm, const char* term, const char* no_color);
TerminalEnv detect_terminal_env();  // from getenv()

// The locale that decides the character set, as the C library picks it: LC_ALL, else LC_CTYPE,
// else LANG (the first that is set and not empty; none is the "C" locale). Its name says whether
// the terminal takes UTF-8, as tmux and ncurses read it: a name without "UTF-8" (C, POSIX,
// en_US.ISO-8859-1) means the half block U+2580 may show as '_' or as three wrong characters.
// (By the name, not setlocale(): a UTF-8 locale that is not installed still names the terminal's.)
struct LocaleCharset {
  std::string variable = "LANG";  // the variable that decided, or LANG when none is set
  std::string value;              // its value ("" when none is set)
  bool utf8 = false;
};
LocaleCharset locale_charset_from(const char* lc_all, const char* lc_ctype, const char* lang);
LocaleCharset detect_locale_charset();  // from getenv()

struct TerminalSize {
  int cols = 0, rows = 0;
};

enum class Key : uint8_t {
  Up,
  Down,
  Left,
  Right,
  Char,       // printable ASCII in ch: letters (WASD, q...), '+', '-', ' ' and the rest
  Ctrl,       // a control byte: ch is the letter ('l' for Ctrl-L, 'm' for Enter)
  Escape,     // a lone ESC: nothing followed it within the same read
  WheelUp,
  WheelDown,
  Drag,       // mouse moved with a button held: dx, dy in cells since the last report
  StatusReport,  // ESC[0n: the terminal has read everything up to a status request (not a key)
};

struct InputEvent {
  Key key = Key::Char;
  char ch = 0;
  int button = 0;  // Drag: 0 left, 1 middle, 2 right
  int dx = 0, dy = 0;
};

// Turns terminal input bytes into events: CSI and SS3 arrows (with or without modifiers), SGR
// (1006) mouse reports, status reports (ESC[0n), printable and control bytes. Other escape
// sequences are skipped whole.
// How long a lone ESC waits for the rest of a sequence before it is the Escape key. Over ssh and
// tmux a key's sequence arrives whole; a read cuts one only at its size, with the rest already
// queued. (ncurses waits ESCDELAY, 1 s by default; vim's ttimeoutlen is commonly 50-100 ms.)
inline constexpr int kEscapeWaitMs = 25;

class InputDecoder {
 public:
  static constexpr int kMaxEvents = 1024;  // what Terminal::poll_input returns at most a call
  static constexpr std::size_t kMaxCarry = 64;  // bytes of a sequence cut off by the end of a read
  // Decodes the bytes of one read(). A sequence cut off at the end of the read is kept and
  // completed by the next call; so is a lone ESC, which is the Escape key only once finish_escape
  // says nothing followed it. Returns the number of events stored in out (at most max; further
  // events of this read are lost). ESC and a printable key (Alt+key) are skipped.
  int decode(const char* data, std::size_t n, InputEvent* out, int max);
  bool holds_escape() const;                    // the bytes kept are a lone ESC
  int finish_escape(InputEvent* out, int max);  // if so, emits it as Escape (returns 1) and forgets it
  std::string_view carried() const { return {carry_, carry_len_}; }  // the bytes kept

 private:
  // Decodes one complete item at data[0..n); returns the bytes used, 0 if it is incomplete.
  std::size_t decode_one(const char* data, std::size_t n, InputEvent* out, int& count, int max);
  char carry_[kMaxCarry];
  std::size_t carry_len_ = 0;
  bool dragging_ = false;
  int drag_col_ = 0, drag_row_ = 0;
};

// Every write of frame output goes through this, from whichever thread presents. A signal handler
// that gives the terminal back (a fatal signal, Ctrl-Z) first waits for a write in progress on
// another thread to finish (at most 200 ms) and holds the gate while it restores, so no part of a
// frame reaches the terminal after the restore string. After a fatal signal the gate stays shut:
// the call writes nothing and returns -1 with errno EPIPE (the process is about to die). Otherwise
// it is write(2).
long terminal_write(int fd, const void* data, std::size_t n);

class Terminal {
 public:
  struct Options {
    int in_fd = 0;
    int out_fd = 1;
    bool mouse = false;  // report wheel and drag (modes 1002 + 1006)
    // SIGINT/SIGTERM/SIGHUP only set quit_requested() (the loop then exits and restores)
    // instead of restoring and dying at once.
    bool graceful_quit = false;
  };

  // Throws std::runtime_error if another Terminal is active.
  explicit Terminal(const Options& options);
  Terminal() : Terminal(Options{}) {}
  ~Terminal();
  Terminal(const Terminal&) = delete;
  Terminal& operator=(const Terminal&) = delete;

  // Gives the terminal back now (idempotent), dropping the input not read yet; later calls on
  // this object do nothing.
  void restore();
  // Gives the terminal back at the end of a run, once the answers still on their way are read
  // (`wait` at most), leaving what is typed after them for the shell. If answers are owed by a
  // terminal that has answered before, it writes a fence (mouse reports off, one more request),
  // reads and drops the input up to the fence's answer, and gives the terminal back without
  // flushing its input: any later byte was typed after the end. Otherwise, or without the fence's
  // answer in time, it gives the terminal back as restore() does. Returns whether the fence's
  // answer came (the input was kept). (restore() after the wait had also dropped what came in the
  // same read as the last answer, and after it.)
  bool give_back(std::chrono::milliseconds wait);

  static bool is_terminal(int fd);
  static std::optional<TerminalSize> size_of(int fd);
  std::optional<TerminalSize> size() const;

  // Reads all pending input without blocking and decodes it. The span is valid until the next
  // call.
  std::span<const InputEvent> poll_input();

  // The status requests that end the frames (ConsolePresenter::Options::status_requests), counted
  // by whoever sends them and reads the answers: Ctrl-Z first reads the answers still on their way
  // (a second at most) before it gives the terminal back, or they would be typed into the shell.
  // Lock-free, from any thread; SIGCONT forgets what was not answered before the stop.
  static void note_status_request_sent();       // before its frame is written
  static void note_status_request_written();    // its frame is written whole: an answer can come
  static void note_status_request_withdrawn();  // counted, and then not written after all
  static void note_status_answer_read();
  // How long a stop waits for the answers (at most a second, the default): their reader knows the
  // round trip. An answer read, or cut by the read, just before the stop is never counted, and the
  // stop had waited its whole second for it at --fps 0 in tmux, every other time.
  static void note_answer_wait(int ms);

  // Flags set by signals; each call consumes the flag.
  bool resized();        // SIGWINCH: query size() and resize the frame
  bool needs_repaint();  // SIGCONT: the screen content is lost, invalidate the presenter
  bool quit_requested() const;
  int quit_signal() const;  // the signal quit_requested() stands for (SIGINT, SIGTERM or SIGHUP), or 0

  std::string_view enter_string() const { return enter_; }
  std::string_view restore_string() const { return restore_; }

 private:
  void restore_with(int when);  // TCSAFLUSH or TCSADRAIN

  Options options_;
  std::string enter_, restore_;
  bool active_ = false;
  InputDecoder decoder_;
  InputEvent events_[InputDecoder::kMaxEvents];
};

}  // namespace tr
