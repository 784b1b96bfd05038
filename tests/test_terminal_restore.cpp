// `tilerast demo` gives the terminal back on every way out, checked in a real terminal emulator:
// tmux on a private socket in the test's temporary directory (one server per test, killed in
// TearDown). Each case runs the demo from a small shell script inside a pane; the script records
// `stty -g` before, and `stty -g`, `stty -a` and the exit status after. The test delivers the
// event (a signal, an injected failure, a closed pipe, a tiny or resized pane, a refused
// environment) and checks: the demo ended within a bounded wait, the tty modes are the ones from
// before (cooked: icanon and echo), the pane is on the main screen with the cursor shown, and the
// exit status is what README "Terminal" promises. Everything the pane received is logged with
// pipe-pane, to tell whether the alternate screen was ever entered and that nothing was drawn
// after it was left. q, SIGTERM and SIGINT are covered by test_demo_tmux.cpp.
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "shell_util.h"

namespace tr {
namespace {

// Bound of every wait for the demo (start, exit): a hang fails the test instead of blocking it.
constexpr int kWaitMs = 10000;

using test::exists;
using test::kDemoEnv;
using test::read_text;
using test::run_output;
using test::trim;
using test::wait_until;

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> w;
  std::istringstream in(s);
  for (std::string t; in >> t;) w.push_back(t);
  return w;
}

bool has_word(const std::string& s, const std::string& word) {
  for (const std::string& w : words(s))
    if (w == word) return true;
  return false;
}

bool process_alive(pid_t pid) { return ::kill(pid, 0) == 0 || errno == EPERM; }

class TerminalRestore : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/tilerast-restore-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    // No status line: the pane is exactly the size asked for (1x1 included).
    std::ofstream(dir_ + "/tmux.conf") << "set -g status off\n";
    // A private server per test: its socket lives in the test's own directory (tmux -L would
    // leave one per test in /tmp/tmux-UID), so parallel runs cannot meet.
    tmux_ = "tmux -f " + dir_ + "/tmux.conf -S " + dir_ + "/tmux.sock";
    bin_ = TILERAST_BINARY;
  }
  void TearDown() override {
    if (started_server_) std::system((tmux_ + " kill-server >/dev/null 2>&1").c_str());
    if (!HasFailure()) std::system(("rm -rf '" + dir_ + "'").c_str());
    else std::fprintf(stderr, "files kept in %s\n", dir_.c_str());
  }
  static bool have_tmux() { return std::system("command -v tmux >/dev/null 2>&1") == 0; }

  // The demo command line, with the colour environment of the test run neutralised.
  std::string demo(const std::string& args, const std::string& env = kDemoEnv) const {
    return env + " " + bin_ + " demo " + args;
  }
  static std::string std_args(const std::string& size = "40x20") {
    return "--fps 30 --size " + size + " --color truecolor --backend scalar";
  }

  // Starts a cols x rows pane running a script that waits until the pane is being logged, records
  // the tty modes, runs `body` (which must leave the status of interest in $?), records the modes
  // and the status again, prints an end marker and stays (so the screen can be inspected).
  // In `body`, DEMO_PID_EXEC runs a command as a process whose pid is written to the file pid.
  void start(int cols, int rows, const std::string& body) {
    std::string b = body;
    const std::string tag = "DEMO_PID_EXEC ";
    for (std::size_t at; (at = b.find(tag)) != std::string::npos;)
      b.replace(at, tag.size(), "sh -c 'echo $$ > pid.tmp; mv pid.tmp pid; exec ");
    for (std::size_t at = 0; (at = b.find(" END_EXEC", at)) != std::string::npos;) b.replace(at, 9, "'");
    {
      std::ofstream script(dir_ + "/run.sh");
      // Each file the test waits for appears whole (written, then renamed).
      script << "cd " << dir_ << "\n"
             << "ulimit -c 0\n"  // SIGQUIT and SIGABRT would dump core
             << "while [ ! -e go ]; do sleep 0.02; done\n"
             << "stty -g > before\n"
             << b << "\n"
             << "st=$?\n"
             << "stty -g > after_g; stty -a > after_a\n"
             << "echo $st > rc.tmp; mv rc.tmp rc\n"
             << "echo; echo TEST-SCRIPT-DONE\n"
             << "exec sleep 60\n";
    }
    started_server_ = true;
    const std::string cmd = tmux_ + " new-session -d -s t -x " + std::to_string(cols) + " -y " +
                            std::to_string(rows) + " 'sh " + dir_ + "/run.sh'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    ASSERT_EQ(std::system((tmux_ + " pipe-pane -t t -o 'cat >> " + dir_ + "/pane.log'").c_str()), 0);
    std::ofstream(dir_ + "/go").put('\n');
  }

  std::string pane_format(const std::string& format) {
    return trim(run_output(tmux_ + " display-message -p -t t '" + format + "' 2>/dev/null"));
  }
  std::string capture() { return run_output(tmux_ + " capture-pane -p -J -t t 2>/dev/null"); }
  bool tmux_ok(const std::string& args) { return std::system((tmux_ + " " + args + " >/dev/null 2>&1").c_str()) == 0; }

  pid_t demo_pid() {
    if (!wait_until([&] { return exists(dir_ + "/pid"); }, kWaitMs)) return -1;
    return std::atoi(read_text(dir_ + "/pid").c_str());
  }
  bool wait_alternate_screen() {
    return wait_until([&] { return pane_format("#{alternate_on}") == "1"; }, kWaitMs);
  }
  // True once the script recorded the status (so the demo and everything it ran has ended).
  bool wait_exit() { return wait_until([&] { return exists(dir_ + "/rc"); }, kWaitMs); }
  int exit_status() { return std::atoi(trim(read_text(dir_ + "/rc")).c_str()); }
  std::string err() { return read_text(dir_ + "/err"); }
  std::string pane_log() {
    wait_until([&] { return read_text(dir_ + "/pane.log").find("TEST-SCRIPT-DONE") != std::string::npos; }, 3000);
    return read_text(dir_ + "/pane.log");
  }

  // The tty is as before: same modes, cooked and echoing; main screen; cursor shown.
  void expect_restored() {
    const std::string before = read_text(dir_ + "/before"), after = read_text(dir_ + "/after_g");
    EXPECT_FALSE(trim(before).empty());
    EXPECT_EQ(before, after) << "stty -g differs after the demo";
    const std::string a = read_text(dir_ + "/after_a");
    EXPECT_TRUE(has_word(a, "icanon")) << a;
    EXPECT_TRUE(has_word(a, "echo")) << a;
    EXPECT_EQ(pane_format("#{alternate_on}"), "0") << "still on the alternate screen";
    EXPECT_EQ(pane_format("#{cursor_flag}"), "1") << "cursor hidden";
  }

  // The last alternate-screen switch the pane received (none, "h" enter or "l" leave).
  std::string last_alternate_switch() {
    const std::string log = pane_log();
    const std::size_t at = log.rfind("\x1b[?1049");
    return at == std::string::npos || at + 7 >= log.size() ? "none" : log.substr(at + 7, 1);
  }
  // Left the alternate screen last, and nothing drawn after that (a frame still being written by
  // the presenting thread would bring escape sequences; the script only prints plain text).
  void expect_left_cleanly() {
    EXPECT_EQ(last_alternate_switch(), "l");
    const std::string log = pane_log();
    const std::size_t at = log.rfind("\x1b[?1049l");
    if (at == std::string::npos) return;
    const std::string rest = log.substr(at + 8);
    EXPECT_EQ(rest.find('\x1b'), std::string::npos) << "escape sequences after the restore: " << ::testing::PrintToString(rest);
  }

  // A signal delivered to the running demo.
  void signal_case(int sig) {
    start(60, 20, "DEMO_PID_EXEC " + demo(std_args()) + " 2>err END_EXEC");
    const pid_t pid = demo_pid();
    ASSERT_GT(pid, 1) << "the demo never started";
    ASSERT_TRUE(wait_alternate_screen()) << "the demo never took the screen; stderr: " << err();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // some frames in
    ASSERT_FALSE(exists(dir_ + "/rc")) << "the demo ended by itself; stderr: " << err();
    ASSERT_EQ(::kill(pid, sig), 0);
    ASSERT_TRUE(wait_exit()) << "the demo did not end on signal " << sig;
    EXPECT_FALSE(process_alive(pid));
    EXPECT_NE(exit_status(), 0) << err();
    expect_restored();
    expect_left_cleanly();
  }

  std::string dir_, tmux_, bin_;
  bool started_server_ = false;
};

#define REQUIRE_TMUX() \
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH"

// SIGINT, SIGTERM and q: test_demo_tmux.cpp (DemoTmux.RestoresTheTerminalOnExitAndSignals).

TEST_F(TerminalRestore, Sighup) {
  REQUIRE_TMUX();
  signal_case(SIGHUP);
  // Graceful: the loop ends, restores and says why, and exits as the signal would have.
  EXPECT_EQ(exit_status(), 128 + SIGHUP) << err();
  EXPECT_NE(err().find("stopped by a signal"), std::string::npos) << err();
}

TEST_F(TerminalRestore, Sigquit) {
  REQUIRE_TMUX();
  signal_case(SIGQUIT);
  EXPECT_EQ(exit_status(), 128 + SIGQUIT) << "restore, then die of the signal; stderr: " << err();
}

// Any signal that ends the process by default, not only the usual ones (SIGUSR1 and SIGALRM had
// left the terminal raw, in the alternate screen).
TEST_F(TerminalRestore, UncommonFatalSignalsRestoreToo) {
  REQUIRE_TMUX();
  signal_case(SIGUSR1);
  EXPECT_EQ(exit_status(), 128 + SIGUSR1) << err();
}

TEST_F(TerminalRestore, ExceptionInTheLoopPrintsTheErrorOnTheMainScreen) {
  REQUIRE_TMUX();
  // stderr stays on the pane: the error line must land on the main screen, after the restore.
  start(60, 20, demo(std_args(), kDemoEnv + " TILERAST_TEST_THROW_AT_FRAME=5"));
  ASSERT_TRUE(wait_exit()) << "no exit after the injected exception";
  EXPECT_EQ(exit_status(), 1);
  expect_restored();
  expect_left_cleanly();
  const std::string screen = capture();
  EXPECT_NE(screen.find("tilerast: error: test failure injected at frame 5"), std::string::npos) << screen;
}

TEST_F(TerminalRestore, AbortRestoresThenDiesOfSigabrt) {
  REQUIRE_TMUX();
  start(60, 20, demo(std_args(), kDemoEnv + " TILERAST_TEST_ABORT_AT_FRAME=5") + " 2>err");
  ASSERT_TRUE(wait_exit()) << "no exit after the injected abort";
  EXPECT_NE(err().find("assertion failed (injected at frame 5)"), std::string::npos) << err();
  EXPECT_EQ(exit_status(), 128 + SIGABRT) << err();
  expect_restored();
  expect_left_cleanly();
}

TEST_F(TerminalRestore, ClosedPipeEndsPromptlyAndLeavesTheTerminalAlone) {
  REQUIRE_TMUX();
  // 100000 frames at 60 fps would take half an hour: only the closed pipe can end this in time.
  start(60, 20,
        "(" + demo("--frames 100000 --size 40x20") + " 2>err; echo $? > demo_rc) | head -c 100 > /dev/null");
  ASSERT_TRUE(wait_exit()) << "the demo kept running after its reader left; stderr: " << err();
  EXPECT_EQ(exit_status(), 0);
  ASSERT_TRUE(wait_until([&] { return !trim(read_text(dir_ + "/demo_rc")).empty(); }, 2000));
  EXPECT_EQ(trim(read_text(dir_ + "/demo_rc")), "0") << "README: a reader going away is exit 0; stderr: " << err();
  expect_restored();
  EXPECT_EQ(last_alternate_switch(), "none") << "stdout is a pipe: the terminal is not the demo's";
}

// A pane of cols x rows, the demo following its size: it runs, survives while_running, quits on q.
class TerminalRestoreTiny : public TerminalRestore {
 protected:
  void run(int cols, int rows, const std::function<void()>& while_running = {}) {
    start(cols, rows, "DEMO_PID_EXEC " + demo("--fps 30 --color truecolor --backend scalar") + " 2>err END_EXEC");
    ASSERT_EQ(pane_format("#{pane_width}x#{pane_height}"), std::to_string(cols) + "x" + std::to_string(rows));
    const pid_t pid = demo_pid();
    ASSERT_GT(pid, 1);
    ASSERT_TRUE(wait_alternate_screen()) << "the demo never took the screen; stderr: " << err();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (while_running) while_running();
    ASSERT_FALSE(exists(dir_ + "/rc")) << "the demo ended before q (status " << exit_status() << "): " << err();
    ASSERT_TRUE(tmux_ok("send-keys -t t q"));
    ASSERT_TRUE(wait_exit()) << "the demo did not quit on q";
    EXPECT_FALSE(process_alive(pid));
    EXPECT_EQ(exit_status(), 0) << err();
    expect_restored();
    expect_left_cleanly();
  }
};

TEST_F(TerminalRestoreTiny, OneByOnePane) {
  REQUIRE_TMUX();
  run(1, 1);
}

TEST_F(TerminalRestoreTiny, TwoByTwoPane) {
  REQUIRE_TMUX();
  run(2, 2);
}

TEST_F(TerminalRestoreTiny, ResizedToOneColumnAndBack) {
  REQUIRE_TMUX();
  run(60, 20, [&] {
    ASSERT_TRUE(tmux_ok("resize-window -t t -x 1 -y 20"));
    EXPECT_EQ(pane_format("#{pane_width}"), "1");
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    ASSERT_FALSE(exists(dir_ + "/rc")) << "the demo ended in a one-column pane: " << err();
    ASSERT_TRUE(tmux_ok("resize-window -t t -x 60 -y 20"));
    EXPECT_EQ(pane_format("#{pane_width}"), "60");
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
  });
}

// Refused before the terminal is touched: one line on stderr, exit 1, the alternate screen never
// entered.
TEST_F(TerminalRestore, DumbTermIsRefusedWithoutTouchingTheTerminal) {
  REQUIRE_TMUX();
  start(60, 20, demo("--fps 30 --size 40x20 --backend scalar", kDemoEnv + " TERM=dumb") + " 2>err");
  ASSERT_TRUE(wait_exit());
  EXPECT_NE(exit_status(), 0);
  EXPECT_EQ(exit_status(), 1);
  const std::string e = err();
  EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 1) << e;
  EXPECT_EQ(e.rfind("tilerast: error: TERM is unset or dumb", 0), 0u) << e;
  EXPECT_NE(e.find("--color truecolor"), std::string::npos) << e;
  expect_restored();
  EXPECT_EQ(last_alternate_switch(), "none");
}

TEST_F(TerminalRestore, NoColorIsRefusedWithoutTouchingTheTerminal) {
  REQUIRE_TMUX();
  start(60, 20, demo("--fps 30 --size 40x20 --backend scalar", kDemoEnv + " NO_COLOR=1") + " 2>err");
  ASSERT_TRUE(wait_exit());
  EXPECT_NE(exit_status(), 0);
  EXPECT_EQ(exit_status(), 1);
  const std::string e = err();
  EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 1) << e;
  EXPECT_EQ(e.rfind("tilerast: error: NO_COLOR is set", 0), 0u) << e;
  expect_restored();
  EXPECT_EQ(last_alternate_switch(), "none");
}

// A terminal that hangs up (the ssh link gone) with frames unanswered: the demo ends at once. Its
// wait for the answers had polled the hung-up input, readable at end of file, and spun a core until
// the stall limit (a second here, up to 8 s over a slow link). The demo runs on a pty of its own as
// its controlling terminal; the "terminal" answers the first status request, reads nothing more,
// and closes its end, which hangs the pty up (SIGHUP).
TEST(TerminalHangup, EndsAtOnceWithFramesUnanswered) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "timed against a one-second limit, too tight under the sanitizers";
#else
  int master = -1;
  const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setenv("LC_ALL", "C.UTF-8", 1);
    ::setenv("TERM", "xterm-256color", 1);
    ::unsetenv("NO_COLOR");
    const char* bin = TILERAST_BINARY;
    ::execl(bin, bin, "demo", "--fps", "30", "--size", "120x80", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::string out;
  bool answered = false;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!answered && std::chrono::steady_clock::now() < give_up) {
    pollfd pfd{master, POLLIN, 0};
    if (::poll(&pfd, 1, 50) <= 0) continue;
    char buf[65536];
    const ssize_t n = ::read(master, buf, sizeof buf);
    if (n <= 0) break;
    out.append(buf, std::size_t(n));
    if (out.find("\x1b[5n") != std::string::npos) answered = ::write(master, "\x1b[0n", 4) == 4;
  }
  ASSERT_TRUE(answered);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // frames go on, unread, unanswered
  const auto hung_up = std::chrono::steady_clock::now();
  ::close(master);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const auto took = std::chrono::steady_clock::now() - hung_up;
  EXPECT_LT(took, std::chrono::milliseconds(600));
  // Ended by the hangup (129), or by the write that met it first (1).
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_TRUE(WEXITSTATUS(status) == 128 + SIGHUP || WEXITSTATUS(status) == 1) << WEXITSTATUS(status);
#endif
}

}  // namespace
}  // namespace tr
