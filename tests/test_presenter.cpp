// The console presenter checked through a terminal model: whatever bytes it emits, the model's
// cell grid must equal the frame exactly, frame after frame.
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
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "present/console_presenter.h"
#include "present/terminal.h"
#include "terminal_model.h"

namespace tr {
namespace {

using test::ModelCell;
using test::ModelColor;
using test::TerminalModel;

constexpr std::string_view kMarks = "\x1b[?2026h\x1b[?2026l";

struct Image {
  int w, h, stride;
  std::vector<uint32_t> px;
  Image(int w_, int h_, int pad = 3) : w(w_), h(h_), stride(w_ + pad), px(std::size_t(stride) * h_, pack_rgba(0, 0, 0)) {}
  uint32_t& at(int x, int y) { return px[std::size_t(y) * stride + x]; }
  uint32_t at(int x, int y) const { return px[std::size_t(y) * stride + x]; }
  ImageView view() const { return {px.data(), w, h, stride}; }
};

// A shaded square turning over a static gradient: most cells stay, the edges move.
void draw_pattern(Image& img, int frame) {
  const double a = frame * 0.13;
  const double cx = img.w * 0.5, cy = img.h * 0.5, half = std::min(img.w, img.h) * 0.3;
  for (int y = 0; y < img.h; ++y) {
    for (int x = 0; x < img.w; ++x) {
      const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
      const double u = dx * std::cos(a) + dy * std::sin(a), v = -dx * std::sin(a) + dy * std::cos(a);
      if (std::abs(u) < half && std::abs(v) < half) {
        const double shade = 0.5 + 0.5 * (u / half);
        img.at(x, y) = pack_rgba(uint32_t(60 + 190 * shade), uint32_t(40 + 100 * shade), 30);
      } else {
        img.at(x, y) = pack_rgba(uint32_t(x * 255 / img.w), uint32_t(y * 255 / img.h), 90);
      }
    }
  }
}

void fill_random(Image& img, std::mt19937& rng, int levels = 256) {
  std::uniform_int_distribution<int> d(0, levels - 1);
  const int step = 256 / levels;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) img.at(x, y) = pack_rgba(d(rng) * step, d(rng) * step, d(rng) * step);
}

ModelColor expected_color(uint32_t rgba, ColorMode mode) {
  return mode == ColorMode::Palette256 ? ModelColor::index(nearest_xterm256(rgba)) : ModelColor::rgb(rgba);
}

struct Text {
  int col, row;
  std::string text;
  uint32_t fg, bg;
};

// Strict: a cell whose two pixels are equal must be a space (the cheaper form); visual: a half
// block with fg == bg is accepted too (the naive baseline draws those).
testing::AssertionResult grid_matches(const TerminalModel& model, const Image& img, const ConsolePresenter::Options& opt,
                                      const std::vector<Text>& texts = {}, bool strict = true) {
  if (!model.ok()) return testing::AssertionFailure() << "model error: " << model.error();
  if (!model.idle()) return testing::AssertionFailure() << "stream ended inside a sequence";
  const bool half = opt.glyph == Glyph::HalfBlock;
  const int rows = half ? (img.h + 1) / 2 : img.h;
  if (model.cols() < img.w || model.rows() < rows) return testing::AssertionFailure() << "model too small";
  int bad = 0;
  std::string first;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < img.w; ++c) {
      const ModelCell& cell = model.cell(c, r);
      uint32_t cp;
      ModelColor fg, bg;
      const Text* over = nullptr;
      for (const Text& t : texts)
        if (t.row == r && c >= t.col && c < t.col + int(t.text.size())) over = &t;
      bool ok;
      if (over) {
        cp = uint8_t(over->text[c - over->col]);
        fg = expected_color(over->fg, opt.color);
        bg = expected_color(over->bg, opt.color);
        ok = cell.cp == cp && cell.bg == bg && (cp == ' ' || cell.fg == fg);
      } else {
        const uint32_t top = half ? img.at(c, 2 * r) : img.at(c, r);
        const uint32_t bottom = !half ? top : 2 * r + 1 < img.h ? img.at(c, 2 * r + 1) : opt.clear_color;
        fg = expected_color(top, opt.color);
        bg = expected_color(bottom, opt.color);
        if (fg == bg) {
          ok = (cell.cp == ' ' && cell.bg == bg) || (!strict && cell.cp == 0x2580 && cell.fg == fg && cell.bg == bg);
        } else {
          ok = cell.cp == 0x2580 && cell.fg == fg && cell.bg == bg;
        }
      }
      if (!ok && bad++ == 0) {
        first = "cell (" + std::to_string(c) + "," + std::to_string(r) + ") cp=" + std::to_string(cell.cp) +
                " fg=" + std::to_string(cell.fg.value) + " bg=" + std::to_string(cell.bg.value) +
                " expected fg=" + std::to_string(fg.value) + " bg=" + std::to_string(bg.value);
      }
    }
  }
  if (bad) return testing::AssertionFailure() << bad << " cells differ, first " << first;
  return testing::AssertionSuccess();
}

// Feeds one encoded frame to the model and checks the frame is wrapped in one 2026 pair, or is
// empty (nothing to change; the callers' grid checks tell whether that was so).
testing::AssertionResult feed_frame(TerminalModel& model, std::string_view bytes) {
  if (bytes.empty()) return testing::AssertionSuccess();
  model.reset_counters();
  model.feed(bytes);
  if (!model.ok()) return testing::AssertionFailure() << model.error();
  if (model.sync_begins() != 1 || model.sync_ends() != 1 || model.synchronized())
    return testing::AssertionFailure() << "frame not wrapped in one ?2026h/?2026l pair";
  return testing::AssertionSuccess();
}

TEST(TerminalModel, FailsOnUnknownSequences) {
  TerminalModel a(10, 4);
  a.feed("\x1b[6n");  // (a cursor position request: the presenter never sends one; ESC[5n it may)
  EXPECT_FALSE(a.ok());
  TerminalModel a5(10, 4);
  a5.feed("\x1b[5n");
  EXPECT_TRUE(a5.ok()) << a5.error();
  EXPECT_EQ(a5.status_requests(), 1);
  TerminalModel b(10, 4);
  b.feed("\x1b[4;1H\n");  // LF on the bottom row scrolls
  EXPECT_FALSE(b.ok());
  TerminalModel c(10, 4);
  c.feed("\x1b[1;10Hx\x1b[C");  // CUF in a pending wrap
  EXPECT_FALSE(c.ok());
  TerminalModel d(10, 4);
  d.feed("\x1b[38;2;1;2;3;48;5;17m\xe2\x96\x80");
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d.cell(0, 0).cp, 0x2580u);
  EXPECT_EQ(d.cell(0, 0).fg, ModelColor::rgb(pack_rgba(1, 2, 3)));
  EXPECT_EQ(d.cell(0, 0).bg, ModelColor::index(17));
}

TEST(Presenter, RotatingPatternEveryFrameExact) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(64, 37);
  TerminalModel model(64, 19);
  int64_t later_bytes = 0;
  for (int f = 0; f < 40; ++f) {
    draw_pattern(img, f);
    ASSERT_TRUE(feed_frame(model, p.encode(img.view()))) << "frame " << f;
    ASSERT_TRUE(grid_matches(model, img, opt)) << "frame " << f;
    if (f > 0) later_bytes += p.last_stats().bytes_emitted;
  }
  // The diff must pay off against a full redraw of the same frame.
  ConsolePresenter naive;
  const int64_t naive_bytes = int64_t(naive.naive_encode(img.view()).size());
  EXPECT_LT(later_bytes / 39, naive_bytes / 3);
}

TEST(Presenter, RandomImagesAndRandomEdits) {
  std::mt19937 rng(7);
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(41, 30, 0);
  TerminalModel model(41, 15);
  fill_random(img, rng);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt));
  std::uniform_int_distribution<int> pos(0, 40), n(1, 60), lvl(0, 3);
  for (int f = 0; f < 60; ++f) {
    // Few distinct values make equal halves, equal neighbours and short gaps common.
    const int edits = n(rng);
    for (int e = 0; e < edits; ++e) {
      const int v = lvl(rng) * 85;
      img.at(pos(rng), pos(rng) % 30) = pack_rgba(v, (v * 3) & 255, 255 - v);
    }
    ASSERT_TRUE(feed_frame(model, p.encode(img.view()))) << "frame " << f;
    ASSERT_TRUE(grid_matches(model, img, opt)) << "frame " << f;
  }
  for (int f = 0; f < 5; ++f) {
    fill_random(img, rng, 2);
    ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
    ASSERT_TRUE(grid_matches(model, img, opt));
  }
}

TEST(Presenter, SinglePixelChangeEmitsOneCell) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(30, 20);
  draw_pattern(img, 3);
  TerminalModel model(30, 10);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  const int spots[][2] = {{0, 0}, {29, 0}, {13, 7}, {29, 19}, {0, 19}, {14, 8}, {15, 8}, {28, 1}};
  for (auto [x, y] : spots) {
    img.at(x, y) ^= 0x00402010u;
    ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
    EXPECT_EQ(model.glyphs_printed(), 1) << x << "," << y;
    EXPECT_EQ(p.last_stats().cells_changed, 1);
    ASSERT_TRUE(grid_matches(model, img, opt)) << x << "," << y;
  }
}

TEST(Presenter, UnchangedFrameEmitsNothing) {
  ConsolePresenter p;
  Image img(20, 10);
  draw_pattern(img, 1);
  p.encode(img.view());
  EXPECT_EQ(p.encode(img.view()), "");
  EXPECT_EQ(p.last_stats().cells_changed, 0);
  // Alpha is not shown, so a change of alpha alone is no change.
  for (uint32_t& v : img.px) v &= 0x00ffffffu;
  EXPECT_EQ(p.encode(img.view()), "");
  // The next change is diffed against the frame shown: one cell.
  img.at(3, 4) ^= 0x00ffffffu;
  const std::string_view bytes = p.encode(img.view());
  EXPECT_EQ(p.last_stats().cells_changed, 1);
  EXPECT_EQ(bytes.substr(0, 8), kMarks.substr(0, 8));
}

// With status_requests every frame sent ends with ESC[5n (the terminal's answer tells the demo the
// frame has been read, present/terminal_flow.h); a frame with nothing to send sends no request.
TEST(Presenter, StatusRequestEndsEveryFrameSent) {
  ConsolePresenter::Options opt;
  opt.status_requests = true;
  ConsolePresenter p(opt);
  Image img(20, 10);
  draw_pattern(img, 1);
  TerminalModel model(20, 5);
  std::string bytes(p.encode(img.view()));
  ASSERT_GE(bytes.size(), 12u);
  EXPECT_EQ(bytes.substr(bytes.size() - 12), "\x1b[?2026l\x1b[5n");
  EXPECT_EQ(bytes.find("\x1b[5n"), bytes.size() - 4);  // once
  ASSERT_TRUE(feed_frame(model, bytes));
  EXPECT_EQ(model.status_requests(), 1);
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_EQ(p.encode(img.view()), "");
  img.at(3, 4) ^= 0x00ffffffu;
  bytes = p.encode(img.view());
  EXPECT_EQ(bytes.substr(bytes.size() - 4), "\x1b[5n");
  p.set_naive(true);
  bytes = p.encode(img.view());
  EXPECT_EQ(bytes.substr(bytes.size() - 4), "\x1b[5n");
  // Off (the default), no request.
  ConsolePresenter plain;
  EXPECT_EQ(std::string(plain.encode(img.view())).find("\x1b[5n"), std::string::npos);
}

TEST(Presenter, OddHeightUsesClearColour) {
  ConsolePresenter::Options opt;
  opt.clear_color = pack_rgba(10, 20, 30);
  ConsolePresenter p(opt);
  Image img(9, 5);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 9; ++x) img.at(x, y) = x == 4 ? pack_rgba(10, 20, 30) : pack_rgba(200, x * 20, y * 40);
  TerminalModel model(9, 3);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_EQ(model.cell(4, 2).cp, uint32_t(' '));  // top equals the clear colour: a space
  EXPECT_EQ(model.cell(3, 2).bg, ModelColor::rgb(pack_rgba(10, 20, 30)));
}

TEST(Presenter, ResizeResendsInFull) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image a(40, 20);
  draw_pattern(a, 2);
  TerminalModel m1(40, 10);
  ASSERT_TRUE(feed_frame(m1, p.encode(a.view())));
  ASSERT_TRUE(grid_matches(m1, a, opt));
  for (auto [w, h] : {std::pair{52, 25}, std::pair{17, 8}, std::pair{17, 9}}) {
    Image b(w, h);
    draw_pattern(b, 2);
    TerminalModel m(w, (h + 1) / 2);
    // A resized terminal keeps whatever was there; the clear must cover it.
    m.feed("\x1b[48;2;1;2;3m\x1b[2J\x1b[0m");
    const std::string_view bytes = p.encode(b.view());
    EXPECT_NE(bytes.find("\x1b[2J"), std::string_view::npos);
    EXPECT_EQ(p.last_stats().cells_changed, int64_t(w) * ((h + 1) / 2));
    ASSERT_TRUE(feed_frame(m, bytes));
    ASSERT_TRUE(grid_matches(m, b, opt)) << w << "x" << h;
  }
}

TEST(Presenter, InvalidateResendsInFull) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(20, 12);
  draw_pattern(img, 4);
  TerminalModel model(20, 6);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  TerminalModel fresh(20, 6);  // e.g. after SIGCONT the screen content is gone
  p.invalidate();
  ASSERT_TRUE(feed_frame(fresh, p.encode(img.view())));
  EXPECT_EQ(p.last_stats().cells_changed, 20 * 6);
  ASSERT_TRUE(grid_matches(fresh, img, opt));
}

TEST(Presenter, NearestXterm256IsTheNearestOfCubeAndGreys) {
  EXPECT_EQ(nearest_xterm256(pack_rgba(0, 0, 0)), 16);
  EXPECT_EQ(nearest_xterm256(pack_rgba(255, 255, 255)), 231);
  EXPECT_EQ(nearest_xterm256(pack_rgba(255, 0, 0)), 196);
  EXPECT_EQ(nearest_xterm256(pack_rgba(128, 128, 128)), 244);
  // Random colours, every grey and a grid through the cube (step 5: every level and midpoint's
  // neighbourhood is crossed on each axis).
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> d(0, 255);
  std::vector<uint32_t> colours;
  for (int i = 0; i < 3000; ++i) colours.push_back(pack_rgba(d(rng), d(rng), d(rng)));
  for (int v = 0; v < 256; ++v) colours.push_back(pack_rgba(v, v, v));
  for (int r = 0; r < 256; r += 5)
    for (int g = 0; g < 256; g += 5)
      for (int b = 0; b < 256; b += 5) colours.push_back(pack_rgba(r, g, b));
  for (const uint32_t c : colours) {
    auto dist = [&](uint32_t q) {
      const int dr = int(red_of(c)) - int(red_of(q)), dg = int(green_of(c)) - int(green_of(q)),
                db = int(blue_of(c)) - int(blue_of(q));
      return dr * dr + dg * dg + db * db;
    };
    int best = 1 << 30;
    for (int k = 16; k < 256; ++k) best = std::min(best, dist(xterm256_rgb(uint8_t(k))));
    ASSERT_EQ(dist(xterm256_rgb(nearest_xterm256(c))), best) << std::hex << c;
  }
}

TEST(Presenter, Palette256GridEqualsQuantizedImage) {
  ConsolePresenter::Options opt;
  opt.color = ColorMode::Palette256;
  ConsolePresenter p(opt);
  Image img(48, 27);
  TerminalModel model(48, 14);
  for (int f = 0; f < 15; ++f) {
    draw_pattern(img, f);
    const std::string_view bytes = p.encode(img.view());
    EXPECT_EQ(bytes.find("38;2;"), std::string_view::npos);
    ASSERT_TRUE(feed_frame(model, bytes));
    ASSERT_TRUE(grid_matches(model, img, opt)) << f;
  }
  // A change that quantizes to the same colour is no change.
  const uint32_t before = img.at(5, 5);
  const uint32_t after = before ^ 0x1u;
  ASSERT_EQ(nearest_xterm256(before), nearest_xterm256(after));
  img.at(5, 5) = after;
  EXPECT_EQ(p.encode(img.view()), "");
  std::mt19937 rng(11);
  fill_random(img, rng);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt));
}

TEST(Presenter, SpaceGlyphOnePixelPerCell) {
  ConsolePresenter::Options opt;
  opt.glyph = Glyph::Space;
  ConsolePresenter p(opt);
  Image img(30, 11);
  TerminalModel model(30, 11);
  for (int f = 0; f < 10; ++f) {
    draw_pattern(img, f);
    const std::string_view bytes = p.encode(img.view());
    EXPECT_EQ(bytes.find("\xe2\x96\x80"), std::string_view::npos);
    EXPECT_EQ(bytes.find("\x1b[38;"), std::string_view::npos);  // spaces never need a foreground
    ASSERT_TRUE(feed_frame(model, bytes));
    ASSERT_TRUE(grid_matches(model, img, opt)) << f;
  }
}

TEST(Presenter, HudTextDrawnOverTheImageForOneFrame) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(30, 16);
  draw_pattern(img, 0);
  TerminalModel model(30, 8);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  const std::vector<Text> hud = {{1, 0, "fps 60 q:quit", pack_rgba(255, 255, 255), pack_rgba(0, 0, 0)},
                                 {24, 7, "clip", pack_rgba(255, 255, 0), pack_rgba(0, 0, 90)}};
  for (const Text& t : hud) p.draw_text(t.col, t.row, t.text, t.fg, t.bg);
  p.draw_text(-3, 3, "ab", 0, 0);    // entirely off the left edge
  p.draw_text(28, 100, "zz", 0, 0);  // below the frame
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt, hud));
  EXPECT_EQ(model.cell(1, 0).cp, uint32_t('f'));
  // Text over text that does not change is not resent.
  for (const Text& t : hud) p.draw_text(t.col, t.row, t.text, t.fg, t.bg);
  EXPECT_EQ(p.encode(img.view()), "");
  // Without draw_text the image comes back.
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt));
  p.draw_text(27, 2, "long text", pack_rgba(1, 1, 1), pack_rgba(2, 2, 2));
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt, {{27, 2, "lon", pack_rgba(1, 1, 1), pack_rgba(2, 2, 2)}}));
}

// HUD text is UTF-8: a letter one cell wide (Latin, Greek, Cyrillic) is one cell, sent as its
// UTF-8 bytes; a wide or zero-width character, and each byte of a malformed sequence, is a '?'
// cell, so the text never takes more or fewer cells than it counts. Without half blocks (a
// terminal that may not take UTF-8) every non-ASCII character is a '?'.
TEST(Presenter, HudTextIsUtf8OneCellACharacter) {
  const std::string text = "a\xc3\xb1o \xd0\x96\xce\xbb \xe6\x97\xa5\xcc\x81 \xff\xc3 \xed\xa0\x80!";
  // a, n-tilde, o, space, Cyrillic Zhe, Greek lambda, space, a CJK ideograph (two cells wide), a
  // combining acute (none), space, a byte that starts nothing, a truncated sequence, space, a
  // surrogate (three bytes, each malformed), '!'.
  const std::vector<uint32_t> half = {'a', 0xf1, 'o', ' ', 0x416, 0x3bb, ' ', '?', '?', ' ', '?', '?', ' ', '?', '?', '?', '!'};
  for (const Glyph glyph : {Glyph::HalfBlock, Glyph::Space}) {
    ConsolePresenter::Options opt;
    opt.glyph = glyph;
    ConsolePresenter p(opt);
    Image img(24, 4);
    draw_pattern(img, 0);
    const int rows = glyph == Glyph::HalfBlock ? 2 : 4;
    TerminalModel model(24, rows);
    ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
    p.draw_text(2, 1, text, pack_rgba(255, 255, 255), pack_rgba(0, 0, 0));
    ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
    for (std::size_t i = 0; i < half.size(); ++i) {
      const uint32_t want = glyph == Glyph::HalfBlock || half[i] < 0x80 ? half[i] : '?';
      EXPECT_EQ(model.cell(int(2 + i), 1).cp, want) << "cell " << i;
    }
    // The cell after the text is the picture's again.
    EXPECT_NE(model.cell(int(2 + half.size()), 1).cp, uint32_t('!'));
  }
}

TEST(Presenter, NaiveWritesEveryCellWithBothColours) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(25, 14);
  draw_pattern(img, 5);
  TerminalModel model(25, 7);
  const std::string bytes(p.naive_encode(img.view()));
  ASSERT_TRUE(feed_frame(model, bytes));
  EXPECT_EQ(model.glyphs_printed(), 25 * 7);
  ASSERT_TRUE(grid_matches(model, img, opt, {}, /*strict=*/false));
  std::size_t fg = 0, bg = 0;
  for (std::size_t i = bytes.find("38;2;"); i != std::string::npos; i = bytes.find("38;2;", i + 1)) ++fg;
  for (std::size_t i = bytes.find("48;2;"); i != std::string::npos; i = bytes.find("48;2;", i + 1)) ++bg;
  EXPECT_EQ(fg, 25u * 7);
  EXPECT_EQ(bg, 25u * 7);
  // The diff continues correctly from what the naive frame left.
  draw_pattern(img, 6);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  ASSERT_TRUE(grid_matches(model, img, opt, {}, false));
}

// Byte cost of "ESC[48;2;r;g;bm".
std::size_t bg_sgr_len(int r, int g, int b) {
  return 3 + 5 + std::to_string(r).size() + std::to_string(g).size() + std::to_string(b).size() + 2;
}

TEST(Presenter, CostRuleRewritesShortGapsWithTheSamePen) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(40, 4);
  for (uint32_t& v : img.px) v = pack_rgba(0, 0, 0);
  TerminalModel model(40, 2);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  // Cells 10 and 13 turn grey; 11 and 12 already are. Rewriting the two spaces between (2 bytes)
  // beats any move (CUF = 4 bytes, CUP = 7).
  const uint32_t grey = pack_rgba(120, 120, 120);
  for (int y = 0; y < 2; ++y) img.at(11, y) = img.at(12, y) = grey;
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  for (int y = 0; y < 2; ++y) img.at(10, y) = img.at(13, y) = grey;
  const std::string_view bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  const std::size_t cup = std::string_view("\x1b[1;11H").size();
  // The pen is still grey from the previous frame: no SGR at all.
  const std::size_t expected = kMarks.size() + cup + 4;
  EXPECT_EQ(bytes.size(), expected) << testing::PrintToString(std::string(bytes));
  const std::size_t with_absolute_move = kMarks.size() + cup + 1 + 7 + 1;
  EXPECT_LT(bytes.size(), with_absolute_move);
}

TEST(Presenter, CostRuleSkipsGapsWhoseRewriteNeedsAnotherPen) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(40, 2);
  for (uint32_t& v : img.px) v = pack_rgba(0, 0, 0);
  TerminalModel model(40, 1);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  // 20 and 22 turn white, 21 stays black: rewriting it costs two SGRs, CUF costs 3 bytes.
  // 30 and 33 turn white with two black cells between: CUF "ESC[2C" costs 4.
  const uint32_t white = pack_rgba(255, 255, 255);
  for (int x : {20, 22, 30, 33}) img.at(x, 0) = img.at(x, 1) = white;
  const std::string_view bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_EQ(model.glyphs_printed(), 4);
  const std::size_t head = kMarks.size() + std::string_view("\x1b[1;21H").size() + bg_sgr_len(255, 255, 255);
  EXPECT_EQ(bytes.size(), head + 1 + 3 + 1 + std::string_view("\x1b[7C").size() + 1 + 4 + 1);
  // Never more than moving with absolute addresses would cost.
  EXPECT_LE(bytes.size(), head + 1 + (7 + 1) + (7 + 1) + (7 + 1));
}

TEST(Presenter, ColourCodesOnlyWherePenChanges) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(30, 2);
  TerminalModel model(30, 1);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  for (int x = 5; x < 15; ++x) {
    img.at(x, 0) = pack_rgba(1, 22, 133);
    img.at(x, 1) = pack_rgba(4, 5, 6);
  }
  std::string_view bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  const std::string_view sgr_both = "\x1b[38;2;1;22;133;48;2;4;5;6m";
  EXPECT_EQ(bytes, std::string(kMarks.substr(0, 8)) + "\x1b[1;6H" + std::string(sgr_both) + [] {
                         std::string s;
                         for (int i = 0; i < 10; ++i) s += "\xe2\x96\x80";
                         return s;
                       }() + std::string(kMarks.substr(8)));
  // Only the foreground changes: one SGR with only 38;2.
  for (int x = 5; x < 15; ++x) img.at(x, 0) = pack_rgba(200, 0, 0);
  bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_EQ(bytes.size(), kMarks.size() + std::string_view("\x1b[1;6H\x1b[38;2;200;0;0m").size() + 30);
}

TEST(Presenter, NewRowUsesTheCheapestMove) {
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(120, 6);
  for (uint32_t& v : img.px) v = pack_rgba(0, 0, 0);
  TerminalModel model(120, 3);
  ASSERT_TRUE(feed_frame(model, p.encode(img.view())));
  // The last column of row 0 (pending wrap), then column 2 of row 1: CR LF ESC[2C (7 bytes)
  // rather than ESC[2;3H (6)... the absolute one is cheaper here, and must be chosen.
  const uint32_t c = pack_rgba(9, 9, 9);
  img.at(119, 0) = img.at(119, 1) = c;
  img.at(2, 2) = img.at(2, 3) = c;
  std::string_view bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_NE(bytes.find("\x1b[2;3H"), std::string_view::npos);
  // Row 1 column 0 after the end of row 0: CR LF (2 bytes) beats ESC[3H.
  img.at(119, 2) = img.at(119, 3) = pack_rgba(0, 0, 0);
  img.at(0, 4) = img.at(0, 5) = c;
  bytes = p.encode(img.view());
  ASSERT_TRUE(feed_frame(model, bytes));
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_NE(bytes.find("\r\n"), std::string_view::npos);
}

// --- present() on real file descriptors -------------------------------------------------------

std::string drain_fd(int fd) {
  std::string out;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n <= 0) break;
    out.append(buf, std::size_t(n));
  }
  return out;
}

TEST(Presenter, NonBlockingPipeDropsFramesAndStaysExact) {
  int fds[2];
  ASSERT_EQ(::pipe2(fds, O_NONBLOCK), 0);
  ::fcntl(fds[1], F_SETPIPE_SZ, 4096);
  ConsolePresenter::Options opt;
  opt.flush_timeout_ms = 0;
  ConsolePresenter p(opt);
  std::mt19937 rng(5);
  Image img(80, 48);
  TerminalModel model(80, 24);
  fill_random(img, rng);
  // ~70 KB frame into a 4 KB pipe: part is written, the rest is queued.
  EXPECT_EQ(p.present(img.view(), fds[1]), PresentResult::Pending);
  EXPECT_TRUE(p.has_pending());
  EXPECT_GT(p.last_stats().bytes_written, 0);
  EXPECT_LT(p.last_stats().bytes_written, p.last_stats().bytes_emitted);
  // Nobody reads: the next frames are dropped, the queued tail stays.
  fill_random(img, rng);
  EXPECT_EQ(p.present(img.view(), fds[1]), PresentResult::Dropped);
  EXPECT_TRUE(p.last_stats().dropped);
  EXPECT_EQ(p.totals().frames_dropped, 1);
  // The reader catches up a little at a time; each present() moves the stream on; in the end
  // the latest frame is on screen exactly.
  int sent = 0;
  for (int i = 0; i < 1000 && sent < 3; ++i) {
    model.feed(drain_fd(fds[0]));
    ASSERT_TRUE(model.ok()) << model.error();
    if (i % 7 == 0) img.at(i % 80, i % 48) ^= 0x00ff00ffu;
    const PresentResult r = p.present(img.view(), fds[1]);
    if (r == PresentResult::Sent) ++sent;
    ASSERT_NE(r, PresentResult::Error);
  }
  model.feed(drain_fd(fds[0]));
  ASSERT_EQ(sent, 3);
  EXPECT_FALSE(p.has_pending());
  EXPECT_FALSE(model.synchronized());
  ASSERT_TRUE(grid_matches(model, img, opt));
  EXPECT_EQ(p.totals().bytes_written, p.totals().bytes_emitted);
  ::close(fds[0]);
  ::close(fds[1]);
}

TEST(Presenter, FullPipeDropsTheFrameBeforeWritingAnything) {
  int fds[2];
  ASSERT_EQ(::pipe2(fds, O_NONBLOCK), 0);
  ::fcntl(fds[1], F_SETPIPE_SZ, 4096);
  const std::string junk(1 << 16, 'j');
  while (::write(fds[1], junk.data(), junk.size()) > 0) {
  }
  ConsolePresenter::Options opt;
  opt.flush_timeout_ms = 0;
  ConsolePresenter p(opt);
  Image img(20, 10);
  draw_pattern(img, 0);
  EXPECT_EQ(p.present(img.view(), fds[1]), PresentResult::Dropped);
  EXPECT_EQ(p.last_stats().bytes_written, 0);
  EXPECT_FALSE(p.has_pending());
  drain_fd(fds[0]);
  // Nothing was committed: the next frame is still the first, full one.
  TerminalModel model(20, 5);
  EXPECT_EQ(p.present(img.view(), fds[1]), PresentResult::Sent);
  EXPECT_EQ(p.last_stats().cells_changed, 20 * 5);
  ASSERT_TRUE(feed_frame(model, drain_fd(fds[0])));
  ASSERT_TRUE(grid_matches(model, img, opt));
  ::close(fds[0]);
  ::close(fds[1]);
}

TEST(Presenter, ClosedReaderIsAnError) {
  struct sigaction ign {}, old{};
  ign.sa_handler = SIG_IGN;
  ::sigaction(SIGPIPE, &ign, &old);
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  ConsolePresenter p;
  Image img(10, 4);
  EXPECT_EQ(p.present(img.view(), fds[1]), PresentResult::Error);
  EXPECT_EQ(p.last_errno(), EPIPE);
  ::close(fds[1]);
  ::sigaction(SIGPIPE, &old, nullptr);
}

TEST(Presenter, BlockingWriteDeliversWholeFrameInOneWrite) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ConsolePresenter::Options opt;
  ConsolePresenter p(opt);
  Image img(30, 10);
  draw_pattern(img, 8);
  ASSERT_EQ(p.present(img.view(), fds[1]), PresentResult::Sent);
  EXPECT_EQ(p.last_stats().bytes_written, p.last_stats().bytes_emitted);
  ::close(fds[1]);
  TerminalModel model(30, 5);
  ASSERT_TRUE(feed_frame(model, drain_fd(fds[0])));
  ASSERT_TRUE(grid_matches(model, img, opt));
  ::close(fds[0]);
}

}  // namespace
}  // namespace tr
