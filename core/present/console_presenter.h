#pragma once
// Shows frames in a terminal with 24-bit (or 256) colour character cells, sending only what changed.
//
// A cell shows two pixels with U+2580 (upper half block): the top pixel is the foreground, the
// bottom pixel the background; where both are equal it is a space with only the background. The
// presenter keeps the cells the terminal shows and, each frame, emits only the changed cells with
// the cheapest cursor move to reach each run, colour codes only where the pen changes, the whole
// frame in one write() wrapped in synchronized-update marks (ESC[?2026h ... ESC[?2026l).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "../pipeline/framebuffer.h"
#include "../util/aligned_buffer.h"

namespace tr {

enum class ColorMode : uint8_t { TrueColor, Palette256 };
// HalfBlock: two pixels per cell (W x ceil(H/2) cells). Space: one pixel per cell, every cell a
// space with a background colour (W x H cells), for terminals where U+2580 is drawn double width.
enum class Glyph : uint8_t { HalfBlock, Space };

// Nearest xterm-256 colour to an RGB colour among the 6x6x6 cube (16..231) and the grey ramp
// (232..255); the 16 themable system colours are never chosen.
uint8_t nearest_xterm256(uint32_t rgba);
// The RGB an xterm-256 index (16..255) stands for, packed like pack_rgba.
uint32_t xterm256_rgb(uint8_t index);

struct PresentStats {
  int64_t cells_changed = 0;
  int64_t bytes_emitted = 0;  // bytes encoded for this frame (0 for a dropped frame)
  int64_t bytes_written = 0;  // bytes write() accepted during this call (includes an older tail)
  int64_t write_ns = 0;       // time spent in write() and poll()
  bool dropped = false;
};

struct PresentTotals {
  int64_t frames = 0;  // frames encoded (sent or being sent)
  int64_t frames_dropped = 0;
  int64_t cells_changed = 0;
  int64_t bytes_emitted = 0;
  int64_t bytes_written = 0;
  int64_t write_ns = 0;
};

enum class PresentResult : uint8_t {
  Sent,     // the whole frame was written
  Pending,  // the frame is encoded and part of it is still queued (write would block)
  Dropped,  // nothing of this frame was written; the terminal keeps the previous frame
  Error,    // write() failed (errno in last_errno()); the next frame is sent in full
};

class ConsolePresenter {
 public:
  struct Options {
    ColorMode color = ColorMode::TrueColor;
    Glyph glyph = Glyph::HalfBlock;
    // Bottom pixel of the last cell row when the frame height is odd (HalfBlock only).
    uint32_t clear_color = pack_rgba(0, 0, 0);
    // Every cell with both colour codes, a cursor address per row, no diff: the baseline the
    // benchmark compares against (and an A/B switch for the program).
    bool naive = false;
    // How long present() waits for the tail of an earlier frame to drain before giving up on
    // the new frame.
    int flush_timeout_ms = 100;
    // End every frame sent with a device status request (ESC[5n), which the terminal answers with
    // ESC[0n once it has read the frame: how the demo knows how many frames are still on their way
    // (TerminalFlow), beyond what write() can tell (over ssh, the buffers past the pty).
    bool status_requests = false;
  };

  ConsolePresenter() : ConsolePresenter(Options{}) {}
  // Throws std::invalid_argument for a colour mode or glyph that is no value of its enum (as the
  // setters below do).
  explicit ConsolePresenter(const Options& options);

  const Options& options() const { return options_; }
  // Changing the colour mode or glyph resends the next frame in full.
  void set_color_mode(ColorMode mode);
  void set_glyph(Glyph glyph);
  void set_naive(bool naive) { options_.naive = naive; }
  void set_clear_color(uint32_t rgba) { options_.clear_color = rgba; }

  // Cell grid a frame of this size uses.
  int cell_cols(int width) const { return width; }
  int cell_rows(int height) const { return options_.glyph == Glyph::HalfBlock ? (height + 1) / 2 : height; }

  // Forget what the terminal shows: the next frame clears the screen and is sent in full.
  // Call after a resize, SIGCONT, or any output that did not come from this presenter.
  void invalidate();

  // Text drawn over the image cells of the next frame only (a HUD), UTF-8: each character becomes
  // one cell with that character and colours. Printable ASCII, and with half blocks (which say the
  // terminal takes UTF-8) the letters one cell wide of Latin-1, Latin Extended-A and -B, Greek and
  // Cyrillic; any other character, and each byte of a malformed sequence, shows as '?'. Parts
  // outside the frame are clipped.
  void draw_text(int col, int row, std::string_view text, uint32_t fg, uint32_t bg);

  // Encodes the next frame (diffed, or naive if set) and takes it as delivered: the returned
  // bytes (valid until the next call) must reach the terminal in full. encode and present throw
  // std::invalid_argument for an empty or malformed image (as write_png does).
  std::string_view encode(const ImageView& image);
  // The naive full redraw of this frame, whatever the option says.
  std::string_view naive_encode(const ImageView& image);

  // Encodes and writes one frame to fd with a single write() (looping on partial writes and
  // EINTR). Non-blocking fds: see the policy at the definition.
  PresentResult present(const ImageView& image, int fd);
  // Writes the queued tail of an earlier frame, waiting at most timeout_ms (-1: forever).
  // Returns true when nothing is left.
  bool flush(int fd, int timeout_ms);
  bool has_pending() const { return pending_begin_ < pending_end_; }
  int last_errno() const { return last_errno_; }

  const PresentStats& last_stats() const { return stats_; }
  const PresentTotals& totals() const { return totals_; }

 private:
  // What one terminal cell shows. fg is kNoFg for a space (its foreground is invisible), so two
  // spaces with the same background compare equal whatever pen drew them. In 256-colour mode
  // fg and bg are palette indices, otherwise 0xBBGGRR.
  struct Cell {
    uint32_t glyph = 0;  // Unicode code point; 0 = unknown (never equals a real cell)
    uint32_t fg = 0;
    uint32_t bg = 0;
    bool operator==(const Cell&) const = default;
  };
  struct Pen {
    uint32_t fg, bg;
  };
  struct OverlayChar {
    int col, row;
    uint32_t ch;  // a code point, or kBadText for a malformed byte
    uint32_t fg, bg;
  };
  static constexpr uint32_t kNoFg = 0xfffffffeu;
  static constexpr uint32_t kUnknownColor = 0xffffffffu;

  void prepare(const ImageView& image);
  void build_cells(const ImageView& image);
  uint32_t quantize(uint32_t rgba) const;
  void encode_diff();
  void encode_naive();
  void commit();

  // Byte costs and emitters of the pieces of the stream.
  int color_cost(uint32_t c) const;
  int sgr_cost(const Cell& cell, const Pen& pen) const;
  static int glyph_cost(uint32_t glyph) { return glyph < 0x80 ? 1 : glyph < 0x800 ? 2 : 3; }  // its UTF-8 bytes
  char* put_color(char* p, uint32_t c, bool foreground) const;
  char* put_sgr(char* p, const Cell& cell, Pen& pen, bool force_both) const;
  static char* put_glyph(char* p, uint32_t glyph);
  static char* put_cup(char* p, int row, int col);
  static int cup_cost(int row, int col);

  // Writes the queued tail, waiting in poll() up to timeout_ms; false if some is left or on error.
  bool drain(int fd, int timeout_ms, int64_t& written);
  PresentResult drop_frame();

  Options options_;
  int cols_ = 0, rows_ = 0;  // grid of shown_ (0 x 0 before the first frame)
  AlignedBuffer<Cell> shown_;  // what the terminal shows
  AlignedBuffer<Cell> next_;   // the frame being encoded
  bool full_redraw_ = true;
  Pen pen_{kUnknownColor, kUnknownColor};
  // Cursor as the terminal has it; valid_ false when unknown. cur_col_ == cols_ after writing
  // the last column (pending wrap, or past the frame edge: only CR or an absolute move is safe).
  bool cursor_valid_ = false;
  int cur_row_ = 0, cur_col_ = 0;
  // State after the frame in buf_, taken over by commit().
  Pen next_pen_{kUnknownColor, kUnknownColor};
  bool next_cursor_valid_ = false;
  int next_row_ = 0, next_col_ = 0;

  std::unique_ptr<char[]> buf_;
  std::size_t buf_capacity_ = 0;
  std::size_t buf_len_ = 0;
  std::size_t pending_begin_ = 0, pending_end_ = 0;
  int64_t frame_cells_changed_ = 0;

  std::vector<OverlayChar> overlay_;
  PresentStats stats_;
  PresentTotals totals_;
  int last_errno_ = 0;
};

}  // namespace tr
