// `tilerast demo` end to end, in a real terminal emulator: tmux on a private socket. The pane the
// demo drew is captured, decoded back into pixels and compared with the frame the demo dumped;
// the terminal must be given back after q, SIGTERM and SIGINT; a non-terminal stdout is refused or,
// with --frames, written until the reader goes away.
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "present/console_presenter.h"
#include "present/png_writer.h"

#include "shell_util.h"

namespace tr {
namespace {

using test::exists;
using test::kDemoEnv;
using test::read_text;
using test::run_output;
using test::trim;
using test::wait_until;

// The pixels a capture shows: each cell is two pixels (U+2580: fg on top, bg below; a space: bg
// twice). Colours come from SGR 38;2 / 48;2 (and 38;5 / 48;5), in any grouping, with resets
// (0, 39, 49) and other attributes tolerated; the pen carries over line ends as tmux emits it.
// A pixel tmux could show with a default or unknown colour decodes to kUnknown, never matching.
struct DecodedCapture {
  static constexpr uint32_t kUnknown = 0xff000000u;
  int cols = 0, rows = 0;
  std::vector<uint32_t> px;  // cols x (2 * rows), 0xBBGGRR
  std::string error;
  uint32_t at(int x, int y) const { return px[std::size_t(y) * cols + x]; }
};

DecodedCapture decode_capture(const std::string& text, int cols, int rows) {
  DecodedCapture d;
  d.cols = cols;
  d.rows = rows;
  d.px.assign(std::size_t(cols) * rows * 2, DecodedCapture::kUnknown);
  uint32_t fg = DecodedCapture::kUnknown, bg = DecodedCapture::kUnknown;
  bool reverse = false;
  int row = 0, col = 0;
  auto fail = [&](const std::string& why) {
    if (d.error.empty()) d.error = why + " at row " + std::to_string(row) + " col " + std::to_string(col);
  };
  auto put = [&](uint32_t top, uint32_t bottom) {
    if (row < rows && col < cols) {
      d.px[std::size_t(2 * row) * cols + col] = top;
      d.px[std::size_t(2 * row + 1) * cols + col] = bottom;
    }
    ++col;
  };
  auto sgr = [&](const std::string& params) {
    std::vector<int> v;
    std::string cur;
    for (char c : params + ";") {
      if (c == ';' || c == ':') {
        v.push_back(cur.empty() ? 0 : std::atoi(cur.c_str()));
        cur.clear();
      } else {
        cur += c;
      }
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      const int c = v[i];
      if (c == 0) {
        fg = bg = DecodedCapture::kUnknown;
        reverse = false;
      } else if (c == 39) {
        fg = DecodedCapture::kUnknown;
      } else if (c == 49) {
        bg = DecodedCapture::kUnknown;
      } else if (c == 7) {
        reverse = true;
      } else if (c == 27) {
        reverse = false;
      } else if ((c == 38 || c == 48) && i + 1 < v.size()) {
        uint32_t color = DecodedCapture::kUnknown;
        if (v[i + 1] == 2 && i + 4 < v.size()) {
          color = uint32_t(v[i + 2]) | uint32_t(v[i + 3]) << 8 | uint32_t(v[i + 4]) << 16;
          i += 4;
        } else if (v[i + 1] == 5 && i + 2 < v.size()) {
          color = v[i + 2] >= 16 ? xterm256_rgb(uint8_t(v[i + 2])) & 0xffffffu : DecodedCapture::kUnknown;
          i += 2;
        } else {
          fail("bad extended colour");
          return;
        }
        (c == 38 ? fg : bg) = color;
      } else if ((c >= 30 && c <= 37) || (c >= 90 && c <= 97)) {
        fg = DecodedCapture::kUnknown;  // themable palette colours: no fixed RGB
      } else if ((c >= 40 && c <= 47) || (c >= 100 && c <= 107)) {
        bg = DecodedCapture::kUnknown;
      }
    }
  };
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char b = static_cast<unsigned char>(text[i]);
    if (b == 0x1b) {
      if (i + 1 >= text.size() || text[i + 1] != '[') {
        fail("escape other than CSI");
        ++i;
        continue;
      }
      std::size_t j = i + 2;
      while (j < text.size() && (text[j] < 0x40 || text[j] > 0x7e)) ++j;
      if (j >= text.size()) break;
      if (text[j] == 'm') sgr(text.substr(i + 2, j - i - 2));
      else fail(std::string("unexpected CSI ") + text[j]);
      i = j + 1;
    } else if (b == '\n') {
      ++row;
      col = 0;
      ++i;
    } else if (b == ' ') {
      put(reverse ? fg : bg, reverse ? fg : bg);
      ++i;
    } else if (b == 0xe2 && i + 2 < text.size() && static_cast<unsigned char>(text[i + 1]) == 0x96 &&
               static_cast<unsigned char>(text[i + 2]) == 0x80) {
      put(reverse ? bg : fg, reverse ? fg : bg);
      i += 3;
    } else {
      fail("unexpected character " + std::to_string(b));
      put(DecodedCapture::kUnknown, DecodedCapture::kUnknown);
      ++i;
      while (i < text.size() && (static_cast<unsigned char>(text[i]) & 0xc0) == 0x80) ++i;  // rest of a UTF-8 char
    }
  }
  return d;
}

class DemoTmux : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/tilerast-demo-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    tmux_ = "tmux -f /dev/null -L tilerast-test-" + std::to_string(::getpid());
    bin_ = TILERAST_BINARY;
  }
  void TearDown() override {
    if (started_server_) std::system((tmux_ + " kill-server >/dev/null 2>&1").c_str());
    std::system(("rm -rf '" + dir_ + "'").c_str());
  }
  static bool have_tmux() { return std::system("command -v tmux >/dev/null 2>&1") == 0; }

  // Starts a detached session running `command` (a shell command line) in a cols x rows pane.
  void new_session(const std::string& name, int cols, int rows, const std::string& command) {
    started_server_ = true;
    const std::string cmd = tmux_ + " new-session -d -s " + name + " -x " + std::to_string(cols) + " -y " +
                            std::to_string(rows) + " \"" + command + "\"";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  std::string pane_format(const std::string& name, const std::string& format) {
    return trim(run_output(tmux_ + " display-message -p -t " + name + " '" + format + "' 2>/dev/null"));
  }
  std::string capture(const std::string& name) { return run_output(tmux_ + " capture-pane -p -e -N -t " + name); }
  std::string demo() const { return kDemoEnv + " " + bin_ + " demo"; }
  void tmux(const std::string& args) { ASSERT_EQ(std::system((tmux_ + " " + args).c_str()), 0) << args; }

  // A session running the demo for `frames` frames of `size` pixels (no HUD, uncapped, scalar),
  // dumping the last to dir_/last.png, holding it, and writing its exit status to dir_/rc once q
  // is pressed; `redirect` goes after the demo's arguments (such as "< /dev/null").
  void start_dumping_demo(const std::string& name, int cols, int rows, int frames, const std::string& size,
                          const std::string& redirect = "") {
    new_session(name, cols, rows,
                demo() + " --frames " + std::to_string(frames) + " --hud off --size " + size + " --fps 0 --dump-last-frame " +
                    dir_ + "/last.png --hold --color truecolor --backend scalar " + redirect + " 2>" + dir_ +
                    "/err; echo \\$? > " + dir_ + "/rc; sleep 30");
  }

  // The PNG the demo dumps (--dump-last-frame), once it is there whole; false after 20 s.
  bool wait_for_png(const std::string& png, std::vector<uint32_t>& pixels, int& w, int& h) {
    return wait_until(
        [&] {
          if (!exists(png)) return false;
          try {
            pixels = read_png_rgba(png, w, h);
            return true;
          } catch (const std::exception&) {
            return false;  // still being written
          }
        },
        20000);
  }

  // Expects the pane (cols x rows cells) to show the top-left vw x vh pixels of the w-wide frame,
  // once tmux shows the frame whole (the dump is written after the last frame was handed over).
  void expect_pane_shows(const std::string& name, int cols, int rows, const std::vector<uint32_t>& frame, int w, int vw,
                         int vh) {
    std::string shot, previous;
    wait_until(
        [&] {
          previous = shot;
          shot = capture(name);
          return !previous.empty() && shot == previous;
        },
        5000);
    const DecodedCapture d = decode_capture(shot, cols, rows);
    EXPECT_TRUE(d.error.empty()) << d.error;
    int mismatches = 0;
    std::string first;
    for (int y = 0; y < vh; ++y)
      for (int x = 0; x < vw; ++x) {
        const uint32_t want = frame[std::size_t(y) * w + x] & 0xffffffu, got = d.at(x, y);
        if (want != got && ++mismatches <= 5) {
          char line[96];
          std::snprintf(line, sizeof line, " (%d,%d) want %06x got %08x;", x, y, want, got);
          first += line;
        }
      }
    EXPECT_EQ(mismatches, 0) << "pixels differ:" << first;
  }

  std::string dir_, tmux_, bin_;
  bool started_server_ = false;
};

TEST_F(DemoTmux, PresentsTheDumpedFramePixelForPixel) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const int cols = 80, rows = 21, fw = 80, fh = 40;
  const std::string png = dir_ + "/last.png", rc = dir_ + "/rc";
  start_dumping_demo("px", cols, rows, 30, "80x40");
  int w = 0, h = 0;
  std::vector<uint32_t> expected;
  ASSERT_TRUE(wait_for_png(png, expected, w, h)) << "no PNG; stderr: " << read_text(dir_ + "/err");
  ASSERT_EQ(w, fw);
  ASSERT_EQ(h, fh);
  // The model must be in the picture, or the comparison would prove little.
  int model_pixels = 0;
  for (uint32_t p : expected) model_pixels += (p & 0xffffffu) != (expected[0] & 0xffffffu);
  EXPECT_GT(model_pixels, fw * fh / 20);

  expect_pane_shows("px", cols, rows, expected, fw, fw, fh);

  ASSERT_EQ(std::system((tmux_ + " send-keys -t px q").c_str()), 0);
  ASSERT_TRUE(wait_until([&] { return exists(rc) && !trim(read_text(rc)).empty(); }, 5000)) << "demo did not quit on q";
  EXPECT_EQ(trim(read_text(rc)), "0") << read_text(dir_ + "/err");
  EXPECT_NE(read_text(dir_ + "/err").find("30 frames"), std::string::npos) << read_text(dir_ + "/err");
}

// A --size larger than the pane is shown clipped to it (its rows had wrapped and scrambled the
// picture), and with stdin not a terminal the keys come from the pane's terminal (q had done
// nothing, and the terminal's answers were echoed into the picture).
TEST_F(DemoTmux, ClipsAFrameLargerThanThePaneAndReadsKeysWithoutStdin) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const int cols = 40, rows = 11;
  const std::string png = dir_ + "/last.png", rc = dir_ + "/rc";
  start_dumping_demo("clip", cols, rows, 10, "80x40", "< /dev/null");
  int w = 0, h = 0;
  std::vector<uint32_t> frame;
  ASSERT_TRUE(wait_for_png(png, frame, w, h)) << "no PNG; stderr: " << read_text(dir_ + "/err");
  ASSERT_EQ(w, 80);  // the frame asked for, whole
  ASSERT_EQ(h, 40);
  expect_pane_shows("clip", cols, rows, frame, w, cols, 2 * rows);
  tmux("send-keys -t clip q");
  ASSERT_TRUE(wait_until([&] { return exists(rc) && !trim(read_text(rc)).empty(); }, 5000)) << "demo did not quit on q";
  EXPECT_EQ(trim(read_text(rc)), "0") << read_text(dir_ + "/err");
}

// A held frame (--hold) is drawn again after a resize, clipped to the new size: shrunk and grown
// back, the pane had kept what tmux saved of the small one.
TEST_F(DemoTmux, AHeldFrameIsRedrawnAfterAResize) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const int cols = 60, rows = 12;
  const std::string png = dir_ + "/last.png", rc = dir_ + "/rc";
  start_dumping_demo("hold", cols, rows, 5, "40x20");
  int w = 0, h = 0;
  std::vector<uint32_t> frame;
  ASSERT_TRUE(wait_for_png(png, frame, w, h)) << "no PNG; stderr: " << read_text(dir_ + "/err");
  tmux("resize-window -t hold -x 20 -y 4");
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  expect_pane_shows("hold", 20, 4, frame, w, 20, 8);
  tmux("resize-window -t hold -x " + std::to_string(cols) + " -y " + std::to_string(rows));
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  expect_pane_shows("hold", cols, rows, frame, w, 40, 20);
  tmux("send-keys -t hold q");
  ASSERT_TRUE(wait_until([&] { return exists(rc) && !trim(read_text(rc)).empty(); }, 5000)) << "demo did not quit on q";
  EXPECT_EQ(trim(read_text(rc)), "0") << read_text(dir_ + "/err");
}

// A terminal wider than the largest frame (9000 columns) gets the largest frame, clipped to it; it
// had ended the demo with "frame size 9000x... is outside 1x1 .. 8192x8192".
TEST_F(DemoTmux, ATerminalWiderThanAFrameCanBeGetsTheLargestFrame) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const std::string png = dir_ + "/last.png", rc = dir_ + "/rc";
  new_session("wide", 9000, 6,
              demo() + " --frames 3 --hud off --fps 0 --dump-last-frame " + png + " --color truecolor --backend avx2 2>" + dir_ +
                  "/err; echo \\$? > " + rc + "; sleep 30");
  ASSERT_TRUE(wait_until([&] { return exists(rc) && !trim(read_text(rc)).empty(); }, 20000)) << read_text(dir_ + "/err");
  EXPECT_EQ(trim(read_text(rc)), "0") << read_text(dir_ + "/err");
  int w = 0, h = 0;
  std::vector<uint32_t> frame;
  ASSERT_TRUE(wait_for_png(png, frame, w, h)) << read_text(dir_ + "/err");
  EXPECT_EQ(w, kMaxFrameSide);
  EXPECT_EQ(h, 12);
}

// A resize while the demo is stopped (Ctrl-Z) goes to the shell; after fg the demo lays its frames
// out for the new size (it had gone on drawing rows of the old width, each one wrapping).
TEST_F(DemoTmux, LaysOutAgainAfterAResizeWhileStopped) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const std::string png = dir_ + "/last.png";
  new_session("stop", 60, 20, "sh");
  tmux("send-keys -t stop '" + demo() + " --frames 60 --hud off --fps 30 --dump-last-frame " + png +
       " --hold --color truecolor --backend scalar 2>" + dir_ + "/err' Enter");
  ASSERT_TRUE(wait_until([&] { return pane_format("stop", "#{alternate_on}") == "1"; }, 10000)) << "demo never took the screen";
  tmux("send-keys -t stop C-z");
  ASSERT_TRUE(wait_until([&] { return pane_format("stop", "#{alternate_on}") == "0"; }, 5000)) << "demo did not stop";
  ASSERT_FALSE(exists(png)) << "the demo ended before it was stopped";
  tmux("resize-window -t stop -x 30 -y 10");
  tmux("send-keys -t stop fg Enter");
  int w = 0, h = 0;
  std::vector<uint32_t> frame;
  ASSERT_TRUE(wait_for_png(png, frame, w, h)) << "no PNG; stderr: " << read_text(dir_ + "/err");
  EXPECT_EQ(w, 30);
  EXPECT_EQ(h, 20);
  if (w == 30 && h == 20) expect_pane_shows("stop", 30, 10, frame, w, w, h);
  tmux("send-keys -t stop q");
}

TEST_F(DemoTmux, RestoresTheTerminalOnExitAndSignals) {
  if (!have_tmux()) GTEST_SKIP() << "tmux is not on PATH";
  const std::string d = dir_;
  const std::string args = " --size 40x20 --color truecolor --backend scalar";
  {
    std::ofstream script(d + "/run.sh");
    // Each file the test waits for appears whole (written, then renamed).
    script << "cd " << d << "\n"
           << "stty -g > before\n"
           << demo() << " --frames 20 --fps 60" << args << " 2>err_a\n"
           << "echo $? > rc_a; stty -g > after_a.tmp; mv after_a.tmp after_a\n"
           << "sh -c 'echo $$ > pid_b.tmp; mv pid_b.tmp pid_b; exec " << demo() << " --fps 30" << args << " 2>err_b'\n"
           << "echo $? > rc_b; stty -g > after_b.tmp; mv after_b.tmp after_b\n"
           << "while [ ! -e go_c ]; do sleep 0.05; done\n"  // the test checks the screen first
           << "sh -c 'echo $$ > pid_c.tmp; mv pid_c.tmp pid_c; exec " << demo() << " --fps 30" << args << " 2>err_c'\n"
           << "echo $? > rc_c; stty -g > after_c.tmp; mv after_c.tmp after_c\n"
           << "exec sleep 60\n";
  }
  new_session("rs", 60, 20, "sh " + d + "/run.sh");
  auto has = [&](const std::string& f) { return wait_until([&] { return exists(d + "/" + f); }, 10000); };
  auto screen_restored = [&] {
    EXPECT_EQ(pane_format("rs", "#{alternate_on}"), "0");
    EXPECT_EQ(pane_format("rs", "#{cursor_flag}"), "1");
  };

  ASSERT_TRUE(has("after_a")) << read_text(d + "/err_a");
  EXPECT_EQ(trim(read_text(d + "/rc_a")), "0") << read_text(d + "/err_a");
  EXPECT_EQ(read_text(d + "/before"), read_text(d + "/after_a"));
  // tmux answered the status request that ends each frame, and the demo read the answers as such.
  EXPECT_NE(read_text(d + "/err_a").find("\ndemo: terminal round trip "), std::string::npos) << read_text(d + "/err_a");

  for (const auto& [tag, sig] : {std::pair<std::string, int>{"b", SIGTERM}, {"c", SIGINT}}) {
    SCOPED_TRACE(sig == SIGTERM ? "SIGTERM" : "SIGINT");
    ASSERT_TRUE(has("pid_" + tag));
    const pid_t pid = std::atoi(read_text(d + "/pid_" + tag).c_str());
    ASSERT_GT(pid, 1);
    ASSERT_TRUE(wait_until([&] { return pane_format("rs", "#{alternate_on}") == "1"; }, 10000)) << "demo never took the screen";
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a few frames in
    ASSERT_EQ(::kill(pid, sig), 0);
    ASSERT_TRUE(has("after_" + tag)) << "demo did not exit on the signal";
    EXPECT_EQ(read_text(d + "/before"), read_text(d + "/after_" + tag));
    screen_restored();
    std::ofstream(d + "/go_c").put('\n');
  }
}

TEST(DemoTmuxNoTerminal, RefusesOrWritesUntilTheReaderLeaves) {
  const std::string bin = TILERAST_BINARY;
  char tmpl[] = "/tmp/tilerast-demo-pipe-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl), nullptr);
  const std::string d = tmpl;

  const int refused = std::system((bin + " demo > /dev/null 2>" + d + "/err1").c_str());
  EXPECT_TRUE(WIFEXITED(refused) && WEXITSTATUS(refused) != 0);
  EXPECT_NE(read_text(d + "/err1").find("standard output is not a terminal"), std::string::npos) << read_text(d + "/err1");

  const std::string piped = "timeout 20 sh -c '(env -u NO_COLOR LC_ALL=C.UTF-8 TERM=xterm-256color " + bin +
                            " demo --frames 3 --size 40x20 2>" + d + "/err2; echo $? > " + d + "/rc2) | head -c 100 > " +
                            d + "/head'";
  const int st = std::system(piped.c_str());
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "status " << st << " (124: timed out)";
  EXPECT_EQ(read_text(d + "/head").size(), 100u);
  EXPECT_EQ(trim(read_text(d + "/rc2")), "0") << read_text(d + "/err2");

  // --dump-last-frame writes the frame asked for, without the HUD's row (it had been 8 x 10).
  const std::string dumped = d + "/last.png";
  const int dump = std::system((kDemoEnv + " TERM=xterm-256color " + bin + " demo --frames 2 --size 8x8 --hud on --dump-last-frame " +
                                dumped + " > /dev/null 2>" + d + "/err3").c_str());
  EXPECT_TRUE(WIFEXITED(dump) && WEXITSTATUS(dump) == 0) << read_text(d + "/err3");
  int w = 0, h = 0;
  EXPECT_NO_THROW(read_png_rgba(dumped, w, h));
  EXPECT_EQ(w, 8);
  EXPECT_EQ(h, 8);
  std::system(("rm -rf '" + d + "'").c_str());
}

}  // namespace
}  // namespace tr
