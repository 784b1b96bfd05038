#pragma once
// A small terminal emulator for tests: it parses exactly the subset of the VT/xterm language the
// presenter may emit and fails loudly (ok() false, error() says why) on anything else, including
// moves outside the grid and scrolling, which the presenter must never cause.
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace tr::test {

struct ModelColor {
  enum Kind : uint8_t { Default, Rgb, Index } kind = Default;
  uint32_t value = 0;  // Rgb: r | g << 8 | b << 16; Index: 0..255
  bool operator==(const ModelColor&) const = default;
  static ModelColor rgb(uint32_t rgba) { return {Rgb, rgba & 0xffffffu}; }
  static ModelColor index(uint32_t i) { return {Index, i}; }
};

struct ModelCell {
  uint32_t cp = ' ';
  ModelColor fg, bg;
};

class TerminalModel {
 public:
  TerminalModel(int cols, int rows) : cols_(cols), rows_(rows), cells_(std::size_t(cols) * rows) {}

  void feed(std::string_view bytes) {
    for (char ch : bytes) {
      if (!ok_) return;
      byte(static_cast<unsigned char>(ch));
      ++offset_;
    }
  }
  // True when the stream ended at a boundary (not inside an escape or UTF-8 sequence).
  bool idle() const { return state_ == State::Ground && utf8_left_ == 0; }

  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  const ModelCell& cell(int col, int row) const { return cells_[std::size_t(row) * cols_ + col]; }
  int cursor_col() const { return col_; }
  int cursor_row() const { return row_; }
  bool pending_wrap() const { return pending_wrap_; }

  // Counters since the last reset_counters().
  int glyphs_printed() const { return printed_; }
  int sync_begins() const { return sync_begins_; }
  int status_requests() const { return status_requests_; }  // DSR 5 (ESC[5n): answered, not shown
  int sync_ends() const { return sync_ends_; }
  void reset_counters() { printed_ = sync_begins_ = sync_ends_ = status_requests_ = 0; }

  bool synchronized() const { return mode_2026_; }
  bool cursor_visible() const { return mode_25_; }
  bool alt_screen() const { return mode_1049_; }

 private:
  enum class State { Ground, Escape, Csi };

  void fail(const std::string& why) {
    if (!ok_) return;
    ok_ = false;
    char where[64];
    std::snprintf(where, sizeof(where), " (at byte %zu)", offset_);
    error_ = why + where;
  }

  void byte(unsigned char b) {
    if (utf8_left_ > 0) {
      if ((b & 0xc0) != 0x80) return fail("bad UTF-8 continuation byte");
      utf8_cp_ = (utf8_cp_ << 6) | (b & 0x3f);
      if (--utf8_left_ == 0) print(utf8_cp_);
      return;
    }
    switch (state_) {
      case State::Ground: ground(b); return;
      case State::Escape:
        if (b == '[') {
          state_ = State::Csi;
          params_.clear();
          private_ = false;
          csi_len_ = 0;
          return;
        }
        return fail("unsupported escape sequence ESC " + std::to_string(b));
      case State::Csi: csi(b); return;
    }
  }

  void ground(unsigned char b) {
    if (b == 0x1b) {
      state_ = State::Escape;
    } else if (b == '\r') {
      col_ = 0;
      pending_wrap_ = false;
    } else if (b == '\n') {
      if (row_ + 1 >= rows_) return fail("line feed on the bottom row would scroll");
      ++row_;
      pending_wrap_ = false;
    } else if (b >= 0x20 && b < 0x7f) {
      print(b);
    } else if (b >= 0xc2 && b <= 0xdf) {
      utf8_cp_ = b & 0x1f;
      utf8_left_ = 1;
    } else if (b >= 0xe0 && b <= 0xef) {
      utf8_cp_ = b & 0x0f;
      utf8_left_ = 2;
    } else if (b >= 0xf0 && b <= 0xf4) {
      utf8_cp_ = b & 0x07;
      utf8_left_ = 3;
    } else {
      fail("unexpected byte " + std::to_string(b));
    }
  }

  // xterm auto-wrap: printing in the last column leaves the cursor there with a pending wrap;
  // the next printable wraps to the next row first.
  void print(uint32_t cp) {
    // (The presenter prints the half block, ASCII and, in HUD text, letters from U+00A0 on.)
    if (cp < 0x20 || (cp >= 0x7f && cp < 0xa0)) return fail("unexpected code point " + std::to_string(cp));
    if (pending_wrap_) {
      if (row_ + 1 >= rows_) return fail("auto-wrap on the bottom row would scroll");
      ++row_;
      col_ = 0;
      pending_wrap_ = false;
    }
    cells_[std::size_t(row_) * cols_ + col_] = {cp, fg_, bg_};
    ++printed_;
    if (col_ + 1 == cols_) {
      pending_wrap_ = true;
    } else {
      ++col_;
    }
  }

  void csi(unsigned char b) {
    const bool first = csi_len_++ == 0;
    if (b == '?' && first) {
      private_ = true;
    } else if (b >= '0' && b <= '9') {
      if (params_.empty()) params_.push_back(-1);
      if (params_.back() < 0) params_.back() = 0;
      if (params_.back() > 100000) return fail("CSI parameter too large");
      params_.back() = params_.back() * 10 + (b - '0');
    } else if (b == ';') {
      if (params_.empty()) params_.push_back(-1);
      params_.push_back(-1);
    } else if (b >= 0x40 && b <= 0x7e) {
      state_ = State::Ground;
      dispatch(char(b));
    } else {
      fail("unexpected byte in CSI: " + std::to_string(b));
    }
  }

  int param(std::size_t i, int dflt) const {
    if (i >= params_.size() || params_[i] <= 0) return dflt;
    return params_[i];
  }

  void dispatch(char final) {
    if (private_) {
      if (final != 'h' && final != 'l') return fail(std::string("unsupported private CSI final ") + final);
      const bool on = final == 'h';
      for (int p : params_) {
        switch (p) {
          case 2026:
            if (on && mode_2026_) return fail("nested ?2026h");
            if (!on && !mode_2026_) return fail("?2026l without ?2026h");
            mode_2026_ = on;
            (on ? sync_begins_ : sync_ends_) += 1;
            break;
          case 25: mode_25_ = on; break;
          case 1049: mode_1049_ = on; break;
          case 1000:
          case 1002:
          case 1006: break;
          default: return fail("unsupported private mode " + std::to_string(p));
        }
      }
      return;
    }
    switch (final) {
      case 'H':
      case 'f': {
        const int r = param(0, 1), c = param(1, 1);
        if (params_.size() > 2) return fail("CUP with more than 2 parameters");
        if (r > rows_ || c > cols_) return fail("CUP outside the grid");
        row_ = r - 1;
        col_ = c - 1;
        pending_wrap_ = false;
        return;
      }
      case 'C': return move(0, param(0, 1));
      case 'D': return move(0, -param(0, 1));
      case 'A': return move(-param(0, 1), 0);
      case 'B': return move(param(0, 1), 0);
      case 'J':
        if (param(0, 0) != 2) return fail("only ED 2 is supported");
        for (ModelCell& c : cells_) c = {' ', fg_, bg_};  // xterm erases with the current background
        return;
      case 'm': return sgr();
      case 'n':
        if (params_.size() != 1 || param(0, 0) != 5) return fail("only DSR 5 is supported");
        ++status_requests_;
        return;
      default: return fail(std::string("unsupported CSI final ") + final);
    }
  }

  void move(int drow, int dcol) {
    if (params_.size() > 1) return fail("cursor move with more than 1 parameter");
    const int r = row_ + drow, c = col_ + dcol;
    if (r < 0 || r >= rows_ || c < 0 || c >= cols_) return fail("relative cursor move leaves the grid");
    if (pending_wrap_ && dcol > 0) return fail("CUF during a pending wrap (the position is uncertain)");
    row_ = r;
    col_ = c;
    pending_wrap_ = false;
  }

  void sgr() {
    if (params_.empty()) {
      fg_ = bg_ = {};
      return;
    }
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const int p = params_[i] < 0 ? 0 : params_[i];
      if (p == 0) {
        fg_ = bg_ = {};
      } else if (p == 39) {
        fg_ = {};
      } else if (p == 49) {
        bg_ = {};
      } else if (p == 38 || p == 48) {
        ModelColor& target = p == 38 ? fg_ : bg_;
        if (i + 1 >= params_.size()) return fail("SGR 38/48 without a colour form");
        const int form = params_[i + 1];
        if (form == 2) {
          if (i + 4 >= params_.size()) return fail("SGR 38;2 needs three components");
          uint32_t rgb = 0;
          for (int k = 0; k < 3; ++k) {
            const int v = params_[i + 2 + k];
            if (v < 0 || v > 255) return fail("SGR RGB component out of range");
            rgb |= uint32_t(v) << (8 * k);
          }
          target = ModelColor{ModelColor::Rgb, rgb};
          i += 4;
        } else if (form == 5) {
          if (i + 2 >= params_.size()) return fail("SGR 38;5 needs an index");
          const int v = params_[i + 2];
          if (v < 0 || v > 255) return fail("SGR palette index out of range");
          target = ModelColor::index(uint32_t(v));
          i += 2;
        } else {
          return fail("unsupported SGR colour form");
        }
      } else {
        return fail("unsupported SGR parameter " + std::to_string(p));
      }
    }
  }

  int cols_, rows_;
  std::vector<ModelCell> cells_;
  int row_ = 0, col_ = 0;
  bool pending_wrap_ = false;
  ModelColor fg_, bg_;
  State state_ = State::Ground;
  std::vector<int> params_;
  bool private_ = false;
  int csi_len_ = 0;
  uint32_t utf8_cp_ = 0;
  int utf8_left_ = 0;
  bool ok_ = true;
  std::string error_;
  std::size_t offset_ = 0;
  int printed_ = 0, sync_begins_ = 0, sync_ends_ = 0, status_requests_ = 0;
  bool mode_2026_ = false, mode_25_ = true, mode_1049_ = false;
};

}  // namespace tr::test
