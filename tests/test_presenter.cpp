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

// --- Terminal ---------------------------------------------------------------------------------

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
      Terminal::note_status_request_sent();
      Terminal::note_status_request_written();
      Terminal::note_status_answer_read();
      for (int i = 0; i < unanswered; ++i) {
        Terminal::note_status_request_sent();
        Terminal::note_status_request_written();
      }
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
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(status));
  EXPECT_TRUE(pty.canonical());
  EXPECT_EQ(input_left(pty), "ls\r");
  ::kill(pid, SIGCONT);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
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
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(status));
  ASSERT_EQ(::write(pty.master, "ls\r", 3), 3);
  EXPECT_EQ(input_left(pty), "ls\n");  // (canonical again: the tty maps the CR)
  ::kill(pid, SIGCONT);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
}

}  // namespace
}  // namespace tr
