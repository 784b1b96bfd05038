#include "present/console_presenter.h"
#include "present/terminal.h"

#include <climits>

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <utility>

namespace tr {

namespace {

// Decimal text of 0..255 without printf: colour components are always in this range.
struct Decimal {
  char text[3];
  uint8_t len;
};
constexpr std::array<Decimal, 256> kDecimal = [] {
  std::array<Decimal, 256> t{};
  for (int v = 0; v < 256; ++v) {
    Decimal& d = t[v];
    if (v >= 100) {
      d = {{char('0' + v / 100), char('0' + v / 10 % 10), char('0' + v % 10)}, 3};
    } else if (v >= 10) {
      d = {{char('0' + v / 10), char('0' + v % 10), 0}, 2};
    } else {
      d = {{char('0' + v), 0, 0}, 1};
    }
  }
  return t;
}();

int decimal_len(unsigned v) {
  int n = 1;
  while (v >= 10) {
    v /= 10;
    ++n;
  }
  return n;
}

char* put_byte_decimal(char* p, unsigned v) {
  const Decimal& d = kDecimal[v];
  std::memcpy(p, d.text, 3);  // the table entry is 3 bytes wide; only len of them count
  return p + d.len;
}

char* put_decimal(char* p, unsigned v) {
  if (v < 256) return put_byte_decimal(p, v);
  char tmp[10];
  int n = 0;
  while (v) {
    tmp[n++] = char('0' + v % 10);
    v /= 10;
  }
  while (n) *p++ = tmp[--n];
  return p;
}

template <std::size_t N>
char* put_literal(char* p, const char (&s)[N]) {
  std::memcpy(p, s, N - 1);
  return p + N - 1;
}

constexpr char kSyncBegin[] = "\x1b[?2026h";
constexpr char kSyncEnd[] = "\x1b[?2026l";
constexpr char kClear[] = "\x1b[0m\x1b[2J";
// Device status report request: the terminal answers ESC[0n once it has read everything before it
// (Options::status_requests).
constexpr char kStatusRequest[] = "\x1b[5n";
constexpr uint32_t kHalfBlock = 0x2580;

// A gap longer than this is never cheaper to rewrite than to skip: rewriting costs at least one
// byte per cell, a forward move at most 3 + digits bytes.
constexpr int kMaxRewriteGap = 5;
// Worst case per changed cell: a cursor address of two 4-digit numbers (12 bytes), a combined
// SGR of two 3-digit RGB triples (36), a 3-byte glyph. Rewritten gap cells never cost more than
// the move they replace, so they fit in the same budget.
constexpr std::size_t kMaxCellBytes = 12 + 36 + 3;
constexpr std::size_t kFrameOverhead = 64;  // the marks, a clear and a status request: 8 + 10 + 8 + 4
static_assert(sizeof(kSyncBegin) + sizeof(kClear) + sizeof(kSyncEnd) + sizeof(kStatusRequest) <= kFrameOverhead);

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int cuf_cost(int n) { return n == 1 ? 3 : 3 + decimal_len(unsigned(n)); }

char* put_cuf(char* p, int n) {
  p = put_literal(p, "\x1b[");
  if (n != 1) p = put_decimal(p, unsigned(n));
  *p++ = 'C';
  return p;
}

}  // namespace

uint8_t nearest_xterm256(uint32_t rgba) {
  static constexpr int kLevels[6] = {0, 95, 135, 175, 215, 255};
  // Nearest cube level per channel (the squared distance separates per channel); the
  // thresholds are the midpoints between levels.
  auto level = [](int v) { return v < 48 ? 0 : v < 115 ? 1 : (v - 35) / 40; };
  const int r = int(red_of(rgba)), g = int(green_of(rgba)), b = int(blue_of(rgba));
  const int lr = level(r), lg = level(g), lb = level(b);
  const int cr = kLevels[lr], cg = kLevels[lg], cb = kLevels[lb];
  const int cube_dist = (r - cr) * (r - cr) + (g - cg) * (g - cg) + (b - cb) * (b - cb);
  // Nearest grey 8 + 10k to the mean, which is the nearest grey in squared distance.
  const int sum = r + g + b;
  const int k = std::clamp((sum - 9) / 30, 0, 23);
  const int gv = 8 + 10 * k;
  const int grey_dist = (r - gv) * (r - gv) + (g - gv) * (g - gv) + (b - gv) * (b - gv);
  if (grey_dist < cube_dist) return uint8_t(232 + k);
  return uint8_t(16 + 36 * lr + 6 * lg + lb);
}

uint32_t xterm256_rgb(uint8_t index) {
  static constexpr uint32_t kLevels[6] = {0, 95, 135, 175, 215, 255};
  if (index >= 232) {
    const uint32_t v = 8 + 10 * (index - 232u);
    return pack_rgba(v, v, v);
  }
  if (index < 16) return pack_rgba(0, 0, 0);  // themable; never produced by nearest_xterm256
  const int i = index - 16;
  return pack_rgba(kLevels[i / 36], kLevels[i / 6 % 6], kLevels[i % 6]);
}

namespace {

// A mode cast from a number that names none is refused (it had been drawn as one of the others).
void check_modes(ColorMode color, Glyph glyph) {
  if (color != ColorMode::TrueColor && color != ColorMode::Palette256)
    throw std::invalid_argument("console presenter: colour mode " + std::to_string(int(color)) + " is no ColorMode");
  if (glyph != Glyph::HalfBlock && glyph != Glyph::Space)
    throw std::invalid_argument("console presenter: glyph " + std::to_string(int(glyph)) + " is no Glyph");
}

}  // namespace

ConsolePresenter::ConsolePresenter(const Options& options) : options_(options) {
  check_modes(options.color, options.glyph);
}

void ConsolePresenter::set_color_mode(ColorMode mode) {
  check_modes(mode, options_.glyph);
  if (mode == options_.color) return;
  options_.color = mode;
  invalidate();
}

void ConsolePresenter::set_glyph(Glyph glyph) {
  check_modes(options_.color, glyph);
  if (glyph == options_.glyph) return;
  options_.glyph = glyph;
  invalidate();
}

void ConsolePresenter::invalidate() {
  full_redraw_ = true;
  if (shown_.size()) std::memset(static_cast<void*>(shown_.data()), 0, shown_.size() * sizeof(Cell));
  pen_ = {kUnknownColor, kUnknownColor};
  cursor_valid_ = false;
}

namespace {

constexpr uint32_t kBadText = 0xffffffffu;  // a byte of draw_text's that is no character

// The code point that starts text[i] in UTF-8 and its length in bytes: kBadText and 1 for a byte
// that starts no well-formed sequence (a stray continuation, a truncated, overlong or surrogate
// sequence, or one past U+10FFFF).
std::pair<uint32_t, std::size_t> decode_utf8(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  if (b0 < 0x80) return {b0, 1};
  const std::size_t len = b0 >= 0xc2 && b0 <= 0xdf ? 2 : b0 >= 0xe0 && b0 <= 0xef ? 3 : b0 >= 0xf0 && b0 <= 0xf4 ? 4 : 0;
  if (len == 0 || i + len > text.size()) return {kBadText, 1};
  uint32_t cp = b0 & (0x7f >> len);
  for (std::size_t k = 1; k < len; ++k) {
    if ((byte(i + k) & 0xc0) != 0x80) return {kBadText, 1};
    cp = (cp << 6) | (byte(i + k) & 0x3f);
  }
  constexpr uint32_t kLeast[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kLeast[len] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return {kBadText, 1};
  return {cp, len};
}

// Letters that every terminal draws one cell wide (wcwidth 1): Latin-1 but the soft hyphen,
// Latin Extended-A and -B, the Greek and Cyrillic letters (not their combining marks, which take
// no cell). Outside these, a character's width depends on the terminal's tables (CJK and emoji
// are two cells, combining marks none): a HUD that miscounted its cells would shift the picture.
bool one_cell_letter(uint32_t cp) {
  if (cp >= 0xa0 && cp <= 0x24f) return cp != 0xad;
  if (cp >= 0x386 && cp <= 0x3ce) return cp != 0x387 && cp != 0x38b && cp != 0x38d && cp != 0x3a2;
  return (cp >= 0x400 && cp <= 0x482) || (cp >= 0x48a && cp <= 0x4ff);
}

}  // namespace

void ConsolePresenter::draw_text(int col, int row, std::string_view text, uint32_t fg, uint32_t bg) {
  // Characters beyond INT_MAX columns are off every grid; counting to them would overflow.
  long long at = col;
  for (std::size_t i = 0; i < text.size() && at <= INT_MAX; ++at) {
    const auto [cp, len] = decode_utf8(text, i);
    overlay_.push_back({static_cast<int>(at), row, cp, fg, bg});
    i += len;
  }
}

uint32_t ConsolePresenter::quantize(uint32_t rgba) const {
  return options_.color == ColorMode::Palette256 ? nearest_xterm256(rgba) : (rgba & 0xffffffu);
}

void ConsolePresenter::prepare(const ImageView& image) {
  const int cols = cell_cols(image.width), rows = cell_rows(image.height);
  if (cols != cols_ || rows != rows_) {
    const std::size_t cells = std::size_t(cols) * std::size_t(rows);
    shown_.resize(cells);
    next_.resize(cells);
    cols_ = cols;
    rows_ = rows;
    invalidate();
    const std::size_t need = cells * kMaxCellBytes + std::size_t(rows) * 16 + kFrameOverhead;
    if (need > buf_capacity_) {
      // Not zeroed: only what encoding writes is read. (Zeroing the worst case, kMaxCellBytes a
      // cell, took 0.7 s of a 2000 x 2000 frame's first present, most of it page faults.)
      buf_ = std::make_unique_for_overwrite<char[]>(need);
      buf_capacity_ = need;
    }
  }
}

void ConsolePresenter::build_cells(const ImageView& image) {
  const bool half = options_.glyph == Glyph::HalfBlock;
  const uint32_t clear = quantize(options_.clear_color);
  for (int r = 0; r < rows_; ++r) {
    Cell* out = next_.data() + std::size_t(r) * cols_;
    if (!half) {
      const uint32_t* row = image.pixels + std::size_t(r) * image.stride;
      for (int c = 0; c < cols_; ++c) out[c] = {' ', kNoFg, quantize(row[c])};
      continue;
    }
    const uint32_t* top = image.pixels + std::size_t(2 * r) * image.stride;
    const uint32_t* bottom = 2 * r + 1 < image.height ? top + image.stride : nullptr;
    for (int c = 0; c < cols_; ++c) {
      const uint32_t t = quantize(top[c]);
      const uint32_t b = bottom ? quantize(bottom[c]) : clear;
      out[c] = t == b ? Cell{' ', kNoFg, t} : Cell{kHalfBlock, t, b};
    }
  }
  for (const OverlayChar& o : overlay_) {
    if (o.row < 0 || o.row >= rows_ || o.col < 0 || o.col >= cols_) continue;
    const uint32_t glyph = (o.ch >= 0x20 && o.ch < 0x7f) || (half && one_cell_letter(o.ch)) ? o.ch : '?';
    next_[std::size_t(o.row) * cols_ + o.col] =
        glyph == ' ' ? Cell{' ', kNoFg, quantize(o.bg)} : Cell{glyph, quantize(o.fg), quantize(o.bg)};
  }
  overlay_.clear();
}

int ConsolePresenter::color_cost(uint32_t c) const {
  if (options_.color == ColorMode::Palette256) return 5 + kDecimal[c & 0xff].len;
  return 7 + kDecimal[c & 0xff].len + kDecimal[(c >> 8) & 0xff].len + kDecimal[(c >> 16) & 0xff].len;
}

int ConsolePresenter::sgr_cost(const Cell& cell, const Pen& pen) const {
  const bool fg = cell.glyph != ' ' && cell.fg != pen.fg;
  const bool bg = cell.bg != pen.bg;
  if (!fg && !bg) return 0;
  return 3 + (fg ? color_cost(cell.fg) : 0) + (bg ? color_cost(cell.bg) : 0) + (fg && bg ? 1 : 0);
}

char* ConsolePresenter::put_color(char* p, uint32_t c, bool foreground) const {
  *p++ = foreground ? '3' : '4';
  if (options_.color == ColorMode::Palette256) {
    p = put_literal(p, "8;5;");
    return put_byte_decimal(p, c & 0xff);
  }
  p = put_literal(p, "8;2;");
  p = put_byte_decimal(p, c & 0xff);
  *p++ = ';';
  p = put_byte_decimal(p, (c >> 8) & 0xff);
  *p++ = ';';
  return put_byte_decimal(p, (c >> 16) & 0xff);
}

// Sets the pen for a cell, in one SGR when both colours change. force_both writes both codes
// whatever the pen (the naive baseline); a space then gets its background as foreground too.
char* ConsolePresenter::put_sgr(char* p, const Cell& cell, Pen& pen, bool force_both) const {
  const uint32_t fg_color = cell.glyph == ' ' ? cell.bg : cell.fg;
  const bool fg = force_both || (cell.glyph != ' ' && cell.fg != pen.fg);
  const bool bg = force_both || cell.bg != pen.bg;
  if (!fg && !bg) return p;
  p = put_literal(p, "\x1b[");
  if (fg) {
    p = put_color(p, fg_color, true);
    pen.fg = fg_color;
  }
  if (bg) {
    if (fg) *p++ = ';';
    p = put_color(p, cell.bg, false);
    pen.bg = cell.bg;
  }
  *p++ = 'm';
  return p;
}

char* ConsolePresenter::put_glyph(char* p, uint32_t glyph) {
  if (glyph == kHalfBlock) return put_literal(p, "\xe2\x96\x80");
  if (glyph >= 0x80) {  // a HUD letter (one_cell_letter), two bytes
    *p++ = char(0xc0 | (glyph >> 6));
    *p++ = char(0x80 | (glyph & 0x3f));
    return p;
  }
  *p++ = char(glyph);
  return p;
}

int ConsolePresenter::cup_cost(int row, int col) {
  if (row == 0 && col == 0) return 3;
  if (col == 0) return 3 + decimal_len(unsigned(row + 1));
  return 4 + decimal_len(unsigned(row + 1)) + decimal_len(unsigned(col + 1));
}

char* ConsolePresenter::put_cup(char* p, int row, int col) {
  p = put_literal(p, "\x1b[");
  if (row != 0 || col != 0) p = put_decimal(p, unsigned(row + 1));
  if (col != 0) {
    *p++ = ';';
    p = put_decimal(p, unsigned(col + 1));
  }
  *p++ = 'H';
  return p;
}

void ConsolePresenter::encode_diff() {
  char* const begin = buf_.get();
  char* p = put_literal(begin, kSyncBegin);
  Pen pen = pen_;
  bool cursor_valid = cursor_valid_;
  int cur_row = cur_row_, cur_col = cur_col_;
  if (full_redraw_) {
    p = put_literal(p, kClear);
    pen = {kUnknownColor, kUnknownColor};  // SGR 0: default colours, which no cell uses
  }
  int64_t changed = 0;
  for (int r = 0; r < rows_; ++r) {
    const Cell* want = next_.data() + std::size_t(r) * cols_;
    const Cell* have = shown_.data() + std::size_t(r) * cols_;
    for (int c = 0; c < cols_; ++c) {
      if (want[c] == have[c]) continue;
      ++changed;
      if (!cursor_valid || cur_row != r || cur_col != c) {
        const int target_sgr = sgr_cost(want[c], pen);
        if (cursor_valid && cur_row == r && cur_col < c) {
          // Same row, forward: skip with CUF, or rewrite the unchanged cells in between when
          // that is fewer bytes counting the SGRs it takes (and the one the target then needs).
          const int gap = c - cur_col;
          const int move = std::min(cuf_cost(gap), cup_cost(r, c)) + target_sgr;
          bool rewrite = false;
          if (gap <= kMaxRewriteGap) {
            Pen q = pen;
            int cost = 0;
            for (int k = cur_col; k < c && cost < move; ++k) {
              cost += sgr_cost(want[k], q) + glyph_cost(want[k].glyph);
              if (want[k].glyph != ' ') q.fg = want[k].fg;
              q.bg = want[k].bg;
            }
            rewrite = cost + sgr_cost(want[c], q) < move;
          }
          if (rewrite) {
            for (int k = cur_col; k < c; ++k) {
              p = put_sgr(p, want[k], pen, false);
              p = put_glyph(p, want[k].glyph);
            }
          } else if (cuf_cost(gap) <= cup_cost(r, c)) {
            p = put_cuf(p, gap);
          } else {
            p = put_cup(p, r, c);
          }
        } else if (cursor_valid && cur_row == r - 1 && 2 + (c ? cuf_cost(c) : 0) < cup_cost(r, c)) {
          // CR also ends a pending wrap, so this is safe after the last column too. The target
          // row exists, so LF never scrolls.
          p = put_literal(p, "\r\n");
          if (c) p = put_cuf(p, c);
        } else {
          p = put_cup(p, r, c);
        }
      }
      p = put_sgr(p, want[c], pen, false);
      p = put_glyph(p, want[c].glyph);
      cursor_valid = true;
      cur_row = r;
      cur_col = c + 1;  // == cols_ after the last column: pending wrap, position uncertain
    }
  }
  p = put_literal(p, kSyncEnd);
  if (options_.status_requests) p = put_literal(p, kStatusRequest);
  // A frame with nothing to change sends nothing, not even the synchronized-update marks (16
  // bytes a frame, 960 a second at 60 fps, for a paused model over ssh).
  buf_len_ = changed == 0 && !full_redraw_ ? 0 : std::size_t(p - begin);
  next_pen_ = pen;
  next_cursor_valid_ = cursor_valid;
  next_row_ = cur_row;
  next_col_ = cur_col;
  frame_cells_changed_ = changed;
}

void ConsolePresenter::encode_naive() {
  char* const begin = buf_.get();
  char* p = put_literal(begin, kSyncBegin);
  if (full_redraw_) p = put_literal(p, kClear);
  Pen pen{};
  for (int r = 0; r < rows_; ++r) {
    p = put_cup(p, r, 0);
    const Cell* want = next_.data() + std::size_t(r) * cols_;
    for (int c = 0; c < cols_; ++c) {
      const Cell& cell = want[c];
      p = put_sgr(p, cell, pen, true);
      // The seed's full redraw draws every pixel pair as a half block.
      p = put_glyph(p, cell.glyph == ' ' && options_.glyph == Glyph::HalfBlock ? kHalfBlock : cell.glyph);
    }
  }
  p = put_literal(p, kSyncEnd);
  if (options_.status_requests) p = put_literal(p, kStatusRequest);
  buf_len_ = std::size_t(p - begin);
  next_pen_ = rows_ && cols_ ? pen : pen_;
  next_cursor_valid_ = rows_ && cols_ ? true : cursor_valid_;
  next_row_ = rows_ - 1;
  next_col_ = cols_;
  frame_cells_changed_ = int64_t(rows_) * cols_;
}

void ConsolePresenter::commit() {
  std::swap(shown_, next_);
  pen_ = next_pen_;
  cursor_valid_ = next_cursor_valid_;
  cur_row_ = next_row_;
  cur_col_ = next_col_;
  full_redraw_ = false;
  stats_.cells_changed = frame_cells_changed_;
  stats_.bytes_emitted = int64_t(buf_len_);
  totals_.frames += 1;
  totals_.cells_changed += frame_cells_changed_;
  totals_.bytes_emitted += int64_t(buf_len_);
}

namespace {
// (An empty view, such as a default Framebuffer's, had been read through its null pointer.)
void check_view(const ImageView& image) {
  if (!image.pixels || image.width <= 0 || image.height <= 0 || image.stride < image.width) {
    throw std::invalid_argument("console presenter: an empty or malformed image");
  }
}
}  // namespace

std::string_view ConsolePresenter::encode(const ImageView& image) {
  check_view(image);
  if (has_pending()) {
    // The queued tail is abandoned: the terminal state is unknown from here on.
    pending_begin_ = pending_end_ = 0;
    invalidate();
  }
  stats_ = {};
  prepare(image);
  build_cells(image);
  options_.naive ? encode_naive() : encode_diff();
  commit();
  return {buf_.get(), buf_len_};
}

std::string_view ConsolePresenter::naive_encode(const ImageView& image) {
  const bool naive = std::exchange(options_.naive, true);
  const std::string_view out = encode(image);
  options_.naive = naive;
  return out;
}

bool ConsolePresenter::drain(int fd, int timeout_ms, int64_t& written) {
  const int64_t deadline = timeout_ms < 0 ? 0 : now_ns() + int64_t(timeout_ms) * 1000000;
  while (pending_begin_ < pending_end_) {
    const ssize_t n = terminal_write(fd, buf_.get() + pending_begin_, pending_end_ - pending_begin_);
    if (n > 0) {
      pending_begin_ += std::size_t(n);
      written += n;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      last_errno_ = errno;
      return false;
    }
    int wait_ms = -1;
    if (timeout_ms >= 0) {
      const int64_t left = deadline - now_ns();
      if (left <= 0) return false;
      wait_ms = int((left + 999999) / 1000000);
    }
    pollfd pfd{fd, POLLOUT, 0};
    if (::poll(&pfd, 1, wait_ms) < 0 && errno != EINTR) {
      last_errno_ = errno;
      return false;
    }
  }
  pending_begin_ = pending_end_ = 0;
  return true;
}

bool ConsolePresenter::flush(int fd, int timeout_ms) {
  int64_t written = 0;
  const int64_t t0 = now_ns();
  const bool done = drain(fd, timeout_ms, written);
  totals_.bytes_written += written;
  totals_.write_ns += now_ns() - t0;
  return done;
}

PresentResult ConsolePresenter::drop_frame() {
  overlay_.clear();  // the HUD belonged to the frame that is not shown
  stats_.dropped = true;
  totals_.frames_dropped += 1;
  totals_.bytes_written += stats_.bytes_written;
  totals_.write_ns += stats_.write_ns;
  return PresentResult::Dropped;
}

// Policy for slow or non-blocking outputs. The model (shown_, pen, cursor) always describes what
// the terminal will show once every byte handed to write() so far has arrived:
//  - A frame whose first byte cannot be written (poll says not writable, or write() returns
//    EAGAIN before writing anything) is dropped: nothing is committed, so the next frame is
//    diffed against what the terminal really has.
//  - A frame that blocks part-way is committed, and its unwritten tail stays queued in the
//    frame buffer. The next present() first drains that tail (waiting in poll() at most
//    Options::flush_timeout_ms) before it encodes anything; if the tail does not drain in time,
//    that frame is dropped and the tail stays queued. The buffer is never rebuilt while a tail
//    is queued, so a frame is always delivered whole or not at all.
//  - Any other write error (EPIPE when the reader has gone) returns Error with errno saved and
//    invalidates the model, so the next frame, if any, is sent in full.
PresentResult ConsolePresenter::present(const ImageView& image, int fd) {
  check_view(image);
  stats_ = {};
  last_errno_ = 0;
  if (fd < 0) {  // (poll() skips a negative descriptor: the frame had been dropped, every time)
    last_errno_ = EBADF;
    invalidate();  // (as for any Error: the next frame goes in full)
    overlay_.clear();
    return PresentResult::Error;
  }
  int64_t t0 = now_ns();
  if (has_pending()) {
    const bool done = drain(fd, options_.flush_timeout_ms, stats_.bytes_written);
    stats_.write_ns += now_ns() - t0;
    if (!done) {
      if (last_errno_) {
        pending_begin_ = pending_end_ = 0;
        invalidate();
        overlay_.clear();
        totals_.bytes_written += stats_.bytes_written;
        totals_.write_ns += stats_.write_ns;
        return PresentResult::Error;
      }
      return drop_frame();
    }
  }
  pollfd pfd{fd, POLLOUT, 0};
  if (::poll(&pfd, 1, 0) == 0) return drop_frame();

  prepare(image);
  build_cells(image);
  options_.naive ? encode_naive() : encode_diff();

  t0 = now_ns();
  std::size_t off = 0;
  int error = 0;
  while (off < buf_len_) {
    const ssize_t n = terminal_write(fd, buf_.get() + off, buf_len_ - off);
    if (n > 0) {
      off += std::size_t(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) error = errno;
      break;
    }
  }
  stats_.write_ns += now_ns() - t0;
  stats_.bytes_written += int64_t(off);
  if (off == 0 && !error && buf_len_ > 0) return drop_frame();
  commit();
  totals_.bytes_written += stats_.bytes_written;
  totals_.write_ns += stats_.write_ns;
  if (error) {
    last_errno_ = error;
    invalidate();
    return PresentResult::Error;
  }
  if (off < buf_len_) {
    pending_begin_ = off;
    pending_end_ = buf_len_;
    return PresentResult::Pending;
  }
  return PresentResult::Sent;
}

}  // namespace tr
