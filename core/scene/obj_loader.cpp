#include "scene/obj_loader.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <streambuf>
#include <string_view>
#include <type_traits>
#include <unordered_map>

#include <tiny_obj_loader.h>

#include "util/input_file.h"

namespace tr {

namespace {

namespace fs = std::filesystem;

constexpr std::size_t kMaxTriangles = 50'000'000;
// The vertices are the distinct corners, at most three a triangle: below 2^31 (uint32_t indices and
// the vertex stage's int32_t offsets), so never counted.
static_assert(3 * kMaxTriangles < std::size_t{1} << 31);
constexpr std::size_t kMaxMaterials = std::numeric_limits<uint16_t>::max();  // one more for the default
// OBJ and MTL files are read whole into memory; 50 million faces fit well within this.
constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{4} << 30;
// All textures of one model together (RGBA8): 256 Mi texels = 1 GiB. One texture at the per-side
// limit uses all of it; textures beyond the budget are refused with a warning (Kd colour used).
constexpr std::size_t kMaxModelTexels = std::size_t{1} << 28;
// A file with a thousand broken materials should not bury the user in a thousand lines.
constexpr std::size_t kMaxWarningLines = 8;

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw std::runtime_error(path + ": " + reason);
}

class WarningSink {
 public:
  explicit WarningSink(LoadWarnings* out) : out_(out) {}
  void add(std::string line) {
    if (!out_) return;
    if (shown_ < kMaxWarningLines) {
      out_->messages.push_back(std::move(line));
      ++shown_;
    } else {
      ++dropped_;
    }
  }
  void finish() {
    if (out_ && dropped_ > 0) out_->messages.push_back("... and " + std::to_string(dropped_) + " more warnings");
  }

 private:
  LoadWarnings* out_;
  std::size_t shown_ = 0, dropped_ = 0;
};

std::string read_whole_file(const std::string& path) {
  if (const std::string why = unreadable_file_reason(path, "an OBJ file"); !why.empty()) fail(path, why);
  std::error_code ec;
  if (const auto size = fs::file_size(path, ec); !ec && size > kMaxFileBytes) {
    fail(path, "file is larger than the limit of " + std::to_string(kMaxFileBytes >> 30) + " GiB");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open (") + std::strerror(errno) + ")");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0) fail(path, "cannot read");
  std::string text(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(text.data(), size)) fail(path, "read error");
  return text;
}

// tinyobjloader reads "nan" and "inf" as 0 without a word, so non-finite coordinates written as
// text are caught here (overflowing literals such as 1e999 become infinities and are caught after
// parsing), with malformed numbers and face indices (check_numbers, check_face). The same pass
// collects the mtllib names, to resolve texture paths per MTL file, and counts the triangles the
// faces will make (a face of n corners makes n - 2) so that an enormous file is refused before it
// is parsed (counting face lines, 12,000 lines of 4,096 corners, 100 MB, had passed and made 50
// million triangles in tinyobjloader's quadratic triangulation first).
struct PreScan {
  std::vector<std::string> mtllibs;
  std::size_t triangles = 0;
  std::vector<uint16_t> face_corners;  // of each face of 3 or more corners, in the file's order
  std::size_t short_faces = 0, first_short_face_line = 0;  // fewer than 3 corners: tinyobjloader skips them
};

// tinyobjloader triangulates a polygon in time growing with the square of its corners (a face of
// 100,000 corners took 22 s to load): more are refused.
constexpr int kMaxFaceCorners = 4096;

// What a face's indices may refer to: the positions, texture coordinates and normals (a corner's
// parts, in that order) seen so far, and the largest positive index of each kind with its line, so
// that an index past the end is named with its line (the check after parsing only has the index).
// A relative index counts back from the lines before it; a positive one may refer forward.
struct IndexRange {
  static constexpr const char* kKind[3] = {"position", "texture coordinate", "normal"};
  long long seen[3] = {0, 0, 0};
  long long largest[3] = {0, 0, 0};
  std::size_t largest_line[3] = {0, 0, 0};
};

// The fields of a line, split at spaces and tabs (a CR of a CRLF line ending is a separator too).
template <class F>
void for_each_field(std::string_view line, F&& f) {
  std::size_t p = 0;
  while ((p = line.find_first_not_of(" \t\r", p)) != std::string_view::npos) {
    const std::size_t e = std::min(line.find_first_of(" \t\r", p), line.size());
    f(line.substr(p, e - p));
    p = e;
  }
}

// tinyobjloader reads what is not a number as 0, and a number up to its first stray character, all
// without a word ("v a b c" is the origin, "v 0,5 0 0" is x = 0): every field of a v, vt or vn line
// must be a number whole.
int check_numbers(std::string_view fields, const std::string& path, std::size_t line_no) {
  int count = 0;
  for_each_field(fields, [&](std::string_view field) {
    ++count;
    if (field.size() > 1 && field[0] == '+') field.remove_prefix(1);  // (from_chars takes no '+')
    double value;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (end != field.data() + field.size() || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
      fail(path, "malformed coordinate '" + std::string(field) + "' (line " + std::to_string(line_no) + ")");
    }
  });
  return count;
}

// A face's corners are v, v/t, v//n or v/t/n, each index a non-zero integer (negative: relative)
// within int: tinyobjloader reads "1.5" as 1 and wraps 4294967297 round to 1.
int check_face(std::string_view fields, const std::string& path, std::size_t line_no, IndexRange& range) {
  int corners = 0;
  for_each_field(fields, [&](std::string_view corner) {
    ++corners;
    const auto bad = [&](const char* what) {
      fail(path, what + (" in face corner '" + std::string(corner) + "' (line " + std::to_string(line_no) + ")"));
    };
    int part = 0;
    std::size_t p = 0;
    for (;; ++part) {
      const std::size_t slash = std::min(corner.find('/', p), corner.size());
      const std::string_view index = corner.substr(p, slash - p);
      // Only the texture coordinate of v//n may be left out.
      if (!(index.empty() && part == 1 && slash < corner.size())) {
        long long value = 0;
        const auto [end, ec] = std::from_chars(index.data(), index.data() + index.size(), value);
        if (index.empty() || end != index.data() + index.size() || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          bad("malformed index");
        }
        if (ec == std::errc::result_out_of_range || value == 0 || value > std::numeric_limits<int>::max() ||
            value < -static_cast<long long>(std::numeric_limits<int>::max())) {
          bad("face index out of range");
        }
        if (value < 0 && -value > range.seen[part]) {
          fail(path, "face index " + std::to_string(value) + " out of range, before the first " + IndexRange::kKind[part] + " (line " +
                         std::to_string(line_no) + ")");
        }
        if (value > range.largest[part]) {
          range.largest[part] = value;
          range.largest_line[part] = line_no;
        }
      }
      if (slash == corner.size()) break;
      if (part == 2) bad("malformed index");
      p = slash + 1;
    }
  });
  return corners;
}

PreScan prescan(const std::string& text, const std::string& path) {
  // A NUL byte is in no text file: UTF-16, gzip or an image given as an OBJ had been "no faces",
  // and a NUL inside a line had cut its error message short.
  if (const std::size_t nul = text.find('\0'); nul != std::string::npos) {
    const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(nul), '\n'));
    fail(path, "not a text file (a NUL byte on line " + std::to_string(line) + "; UTF-16, compressed or binary?)");
  }
  // Lines ended by CR alone (classic Mac OS) would be one line, and its first error a puzzle
  // ("malformed coordinate 'v'").
  if (const std::size_t cr = text.find('\r');
      text.find('\n') == std::string::npos && cr != std::string::npos && text.find_first_not_of("\r \t", cr) != std::string::npos) {
    fail(path, "its lines end in CR alone (classic Mac OS line endings); tilerast reads LF or CR LF");
  }
  PreScan scan;
  IndexRange range;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string_view::npos) continue;
    line.remove_prefix(first);
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    // The keyword, then a space or the line's end ("vt" alone is a vt line with no numbers).
    const auto starts = [&](std::string_view kw) {
      return line.size() >= kw.size() && line.substr(0, kw.size()) == kw &&
             (line.size() == kw.size() || line[kw.size()] == ' ' || line[kw.size()] == '\t' || line[kw.size()] == '\r');
    };
    if (starts("f")) {
      const int corners = check_face(line.substr(1), path, line_no, range);
      if (corners > kMaxFaceCorners) {
        fail(path, "face with " + std::to_string(corners) + " corners, more than " + std::to_string(kMaxFaceCorners) +
                       " (line " + std::to_string(line_no) + ")");
      }
      if (corners < 3 && scan.short_faces++ == 0) scan.first_short_face_line = line_no;
      if (corners >= 3) {
        scan.triangles += static_cast<std::size_t>(corners - 2);
        scan.face_corners.push_back(static_cast<uint16_t>(corners));
      }
    } else if (starts("v") || starts("vn") || starts("vt")) {
      const std::size_t kw = std::min(line.find_first_of(" \t\r"), line.size());
      // A number strtod reads as NaN or Inf ("nan", "-inf", "Infinity"); any other word is left
      // to check_numbers, as malformed ("v 0 0 0 nope" had been called non-finite).
      for (std::size_t at = line.find_first_not_of(" \t\r", kw); at < line.size(); at = line.find_first_not_of(" \t\r", at)) {
        const std::size_t tok_end = std::min(line.find_first_of(" \t\r", at), line.size());
        std::string_view tok = line.substr(at, tok_end - at);
        if (!tok.empty() && (tok[0] == '+' || tok[0] == '-')) tok.remove_prefix(1);
        const auto lower_starts = [&](std::string_view word) {
          if (tok.size() < word.size()) return false;
          for (std::size_t k = 0; k < word.size(); ++k)
            if (std::tolower(static_cast<unsigned char>(tok[k])) != word[k]) return false;
          return true;
        };
        if (lower_starts("nan") || lower_starts("inf")) {
          fail(path, "non-finite coordinate '" + std::string(line.substr(at, tok_end - at)) + "' (line " +
                         std::to_string(line_no) + ")");
        }
        at = tok_end;
      }
      // v x y z [w] (or with r g b), vn x y z, vt u [v [w]]: tinyobjloader fills what is missing
      // with 0, and drops a v with no number at all, so that later indices point elsewhere.
      const int numbers = check_numbers(line.substr(kw), path, line_no);
      const int least = kw == 1 ? 3 : line[1] == 'n' ? 3 : 1;
      if (numbers < least) {
        fail(path, std::string(line.substr(0, kw)) + " with " + std::to_string(numbers) + " numbers, fewer than " +
                       std::to_string(least) + " (line " + std::to_string(line_no) + ")");
      }
      ++range.seen[kw == 1 ? 0 : line[1] == 't' ? 1 : 2];
    } else if (starts("mtllib")) {
      std::size_t p = 6;
      while (p < line.size()) {
        const std::size_t b = line.find_first_not_of(" \t\r", p);
        if (b == std::string_view::npos) break;
        std::size_t e = line.find_first_of(" \t\r", b);
        if (e == std::string_view::npos) e = line.size();
        scan.mtllibs.emplace_back(line.substr(b, e - b));
        p = e;
      }
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (range.largest[k] > range.seen[k]) {
      fail(path, "face index " + std::to_string(range.largest[k]) + " out of range, past the last " + IndexRange::kKind[k] + ", " +
                     std::to_string(range.seen[k]) + " in all (line " + std::to_string(range.largest_line[k]) + ")");
    }
  }
  return scan;
}

// A comment (from '#' to the end of its line) made blanks, the line breaks kept: tinyobjloader
// refuses "f 1 2 3 # note" ("Failed parse `f' line"), though it skips comments on other lines.
void blank_comments(std::string& text) {
  for (std::size_t p = text.find('#'); p != std::string::npos; p = text.find('#', p)) {
    const std::size_t end = std::min(text.find('\n', p), text.size());
    std::fill(text.begin() + static_cast<std::ptrdiff_t>(p), text.begin() + static_cast<std::ptrdiff_t>(end), ' ');
    p = end;
  }
}

// Feeds tinyobjloader from the buffer already in memory, without a copy.
class MemoryBuffer : public std::streambuf {
 public:
  explicit MemoryBuffer(std::string& text) { setg(text.data(), text.data(), text.data() + text.size()); }
};

// MTL files relative to the OBJ, refused unless they are regular files (tinyobjloader would open
// a FIFO or a device and block or read forever) and of a sane size.
class MtlReader : public tinyobj::MaterialReader {
 public:
  explicit MtlReader(fs::path dir) : dir_(std::move(dir)) {}
  bool operator()(const std::string& name, std::vector<tinyobj::material_t>* materials,
                  std::map<std::string, int>* material_map, std::string* warn, std::string* err) override {
    // tinyobjloader splits an mtllib line at spaces only: a tab or a blanked comment after the name
    // stays on it, or comes as an empty name (which had been warned about as the OBJ's directory).
    const std::size_t first = name.find_first_not_of(" \t\r"), last = name.find_last_not_of(" \t\r");
    if (first == std::string::npos) return false;
    const fs::path path = dir_ / name.substr(first, last - first + 1);
    if (const std::string why = unreadable_file_reason(path.string(), "an MTL file"); !why.empty()) {
      if (warn) *warn += "Material file [ " + path.string() + " ] " + (why == "file not found" ? "not found." : why + "; ignored.") + "\n";
      return false;
    }
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || size > kMaxFileBytes) {
      if (warn) *warn += "Material file [ " + path.string() + " ] is larger than 4 GiB; ignored.\n";
      return false;
    }
    std::ifstream file(path, std::ios::binary);
    std::string text(static_cast<std::size_t>(size), '\0');
    if (!file || (size > 0 && !file.read(text.data(), static_cast<std::streamsize>(size)))) {
      if (warn) *warn += "Material file [ " + path.string() + " ] cannot be read.\n";
      return false;
    }
    std::string checks;
    text = checked_mtl(std::move(text), path.string(), &checks);
    MemoryBuffer buf(text);
    std::istream in(&buf);
    tinyobj::LoadMtl(material_map, materials, &in, warn, err);
    if (warn) *warn += checks;  // (after: LoadMtl replaces what *warn held)
    return true;
  }

  // Materials whose Kd was not a colour (they take the default colour).
  bool bad_kd(const std::string& material) const { return bad_kd_.count(material) != 0; }

 private:
  // What tinyobjloader would misread without a word: "Kd 0.5" is grey (g and b default to r, as the
  // MTL format has it; tinyobjloader made it red), a Kd that is not numbers ("Kd nan 0 0", "Kd xyz
  // 1 1") gives its material the default colour with a warning (tinyobjloader read 0 for each),
  // comments and a UTF-8 byte order mark go (a "newmtl red # note" was named with its comment),
  // and map_Kd's options (-s, -o, -clamp...), which tilerast does not apply, are taken off the
  // line with a warning (tinyobjloader reads three numbers after -o, -s and -t, and "-o 0.5
  // tex.png" lost its texture).
  std::string checked_mtl(std::string text, const std::string& path, std::string* warn) {
    if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
    blank_comments(text);
    std::string out;
    out.reserve(text.size() + 64);
    std::string material;
    bool warned_options = false;
    std::size_t line_no = 0;
    for (std::size_t pos = 0; pos < text.size(); pos = std::min(text.find('\n', pos), text.size()) + 1) {
      const std::string_view line(text.data() + pos, std::min(text.find('\n', pos), text.size()) - pos);
      ++line_no;
      const std::string where = "Material file [ " + path + " ] line " + std::to_string(line_no) + ": ";
      std::vector<std::string_view> f;
      for_each_field(line, [&](std::string_view v) { f.push_back(v); });
      if (f.size() >= 2 && f[0] == "newmtl") material = std::string(f[1]);
      if (!f.empty() && f[0] == "Kd") {
        bool numbers = f.size() == 2 || f.size() == 4;
        for (std::size_t i = 1; i < f.size() && numbers; ++i) numbers = is_number(f[i]);
        if (!numbers) {
          bad_kd_.insert(material);
          if (warn) *warn += where + "Kd is not an RGB colour (Kd r [g b]); material '" + material + "' takes the default colour.\n";
        } else if (f.size() == 2) {
          out.append("Kd ").append(f[1]).append(" ").append(f[1]).append(" ").append(f[1]).append("\n");
          continue;
        }
      }
      if (f.size() >= 2 && f[0] == "map_Kd" && f[1].size() > 1 && f[1][0] == '-') {
        const std::size_t name = texture_name_field(f);
        if (warn && !warned_options) *warn += where + "map_Kd's options (" + std::string(f[1]) + " ...) are not applied.\n";
        warned_options = true;
        if (name == f.size()) {
          if (warn) *warn += where + "map_Kd names no file after its options; ignored.\n";
          continue;
        }
        // The name is the rest of the line (it may hold spaces).
        out.append("map_Kd ").append(line.substr(static_cast<std::size_t>(f[name].data() - line.data()))).append("\n");
        continue;
      }
      out.append(line).append("\n");
    }
    return out;
  }

  static bool is_number(std::string_view field) {
    double v;
    const auto [p, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    return ec == std::errc() && p == field.data() + field.size() && std::isfinite(v);
  }

  // The field of a map_Kd line (f[0]) where the texture's name starts, past its options: -o, -s
  // and -t take one to three numbers (NaN and Inf count: "-s nan 1 1 t.png" had been a file named
  // "nan 1 1 t.png"), -mm two values, the format's other options one, and an option it does not
  // have none ("-zzz t.png" had lost t.png as -zzz's value). f.size() when no name is left.
  static std::size_t texture_name_field(const std::vector<std::string_view>& f) {
    static constexpr std::string_view kOneValue[] = {"-blendu", "-blendv", "-bm",      "-boost", "-cc",
                                                     "-clamp",  "-imfchan", "-texres", "-type",  "-colorspace"};
    const auto numeric = [](std::string_view v) {
      double x;
      const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
      return p == v.data() + v.size() && (ec == std::errc() || ec == std::errc::result_out_of_range);
    };
    std::size_t i = 1;
    while (i < f.size() && f[i].size() > 1 && f[i][0] == '-') {
      const std::string_view option = f[i++];
      if (option == "-o" || option == "-s" || option == "-t") {
        for (int k = 0; k < 3 && i + 1 < f.size() && numeric(f[i]); ++k) ++i;
      } else if (option == "-mm") {
        i += 2;
      } else if (std::find(std::begin(kOneValue), std::end(kOneValue), option) != std::end(kOneValue)) {
        ++i;
      }
    }
    return std::min(i, f.size());
  }

  fs::path dir_;
  std::set<std::string> bad_kd_;
};

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> lines;
  std::size_t pos = 0;
  while (pos < s.size()) {
    std::size_t end = s.find('\n', pos);
    if (end == std::string::npos) end = s.size();
    std::string line = s.substr(pos, end - pos);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '.')) line.pop_back();
    if (!line.empty() && line != ".") lines.push_back(line);
    pos = end + 1;
  }
  return lines;
}

struct CornerKey {
  int v, n, t;
  bool operator==(const CornerKey&) const = default;
};

struct CornerKeyHash {
  std::size_t operator()(const CornerKey& k) const {
    uint64_t h = static_cast<uint32_t>(k.v) * 0x9E3779B97F4A7C15ull;
    h ^= (h >> 29) + static_cast<uint32_t>(k.n) * 0xBF58476D1CE4E5B9ull;
    h ^= (h >> 31) + static_cast<uint32_t>(k.t) * 0x94D049BB133111EBull;
    return static_cast<std::size_t>(h ^ (h >> 32));
  }
};

// (tinyobjloader is the build that reads doubles, tinyobjloader_double: see `positions` in load_obj.)
static_assert(std::is_same_v<tinyobj::real_t, double>);
bool finite3(const double* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

// A model whose centre lies this many times its size from the origin is moved next to it before
// its positions become floats: a float far out is too coarse (a teapot 4e6 away has positions in
// steps of 0.25, 183 of its triangles became degenerate). Nearer, positions are the file's numbers
// rounded to float, as they always were.
constexpr double kFarOrigin = 1024.0;

// map_Kd is relative to the MTL file that names it. tinyobjloader does not say which MTL a material
// came from, so each mtllib's directory is tried in order (normally there is just one).
std::string resolve_texture(const std::string& texname, const fs::path& obj_dir, const std::vector<std::string>& mtllibs) {
  const fs::path tex(texname);
  if (tex.is_absolute()) return tex.string();
  std::vector<fs::path> dirs;
  for (const std::string& lib : mtllibs) dirs.push_back((obj_dir / fs::path(lib).parent_path()).lexically_normal());
  if (dirs.empty()) dirs.push_back(obj_dir);
  for (const fs::path& d : dirs) {
    std::error_code ec;
    if (fs::exists(d / tex, ec)) return (d / tex).lexically_normal().string();
  }
  return (dirs.front() / tex).lexically_normal().string();
}

// ---- Faces into triangles -------------------------------------------------------------------------
// tinyobjloader's own split of a polygon overlapped itself where it was concave (a C shape of 8
// corners drew 3 layers where thin, its hole filled), so the faces are read whole and split here:
// a quad as tinyobjloader splits it (along the shorter diagonal: the canonical models keep their
// triangles), a larger polygon by ear clipping in the plane it most faces.

using Corner = tinyobj::index_t;

// Ear clipping of one polygon of n > 4 corners (c), positions `v` (x, y, z a vertex); appends n - 2
// triangles to `out` in the polygon's winding. Where no ear is left (the polygon crosses itself)
// a convex corner is clipped anyway, or failing that any: a fan of the rest had drawn a random
// 4096-corner polygon 1669 layers deep. Collinear corners, or an index past the vertices (which
// the index check after this names), are fanned.
void clip_ears(const Corner* c, int n, const std::vector<double>& v, std::vector<Corner>& out) {
  const auto pos = [&](int i) { return &v[3 * static_cast<std::size_t>(c[i].vertex_index)]; };
  bool in_range = true;
  for (int i = 0; i < n; ++i)
    in_range = in_range && c[i].vertex_index >= 0 && 3 * static_cast<std::size_t>(c[i].vertex_index) + 2 < v.size();
  std::vector<int> left(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) left[static_cast<std::size_t>(i)] = i;
  const auto fan = [&] {
    for (std::size_t k = 1; k + 1 < left.size(); ++k) out.insert(out.end(), {c[left[0]], c[left[k]], c[left[k + 1]]});
  };
  if (!in_range) return fan();  // (the index check after this names the bad index)
  // Newell's normal; the plane of the two other axes keeps the polygon's shape best.
  double nx = 0, ny = 0, nz = 0;
  for (int i = 0; i < n; ++i) {
    const double* a = pos(i);
    const double* b = pos((i + 1) % n);
    nx += (a[1] - b[1]) * (a[2] + b[2]);
    ny += (a[2] - b[2]) * (a[0] + b[0]);
    nz += (a[0] - b[0]) * (a[1] + b[1]);
  }
  const int drop = std::abs(nx) >= std::abs(ny) && std::abs(nx) >= std::abs(nz) ? 0 : std::abs(ny) >= std::abs(nz) ? 1 : 2;
  const int ua = drop == 0 ? 1 : 0, va = drop == 2 ? 1 : 2;
  std::vector<double> px(static_cast<std::size_t>(n)), py(static_cast<std::size_t>(n));
  double area2 = 0;
  for (int i = 0; i < n; ++i) {
    px[static_cast<std::size_t>(i)] = pos(i)[ua];
    py[static_cast<std::size_t>(i)] = pos(i)[va];
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    area2 += px[std::size_t(i)] * py[std::size_t(j)] - px[std::size_t(j)] * py[std::size_t(i)];
  }
  if (!(area2 != 0)) return fan();
  const double s = area2 > 0 ? 1.0 : -1.0;
  // Twice the signed area of (a, b, p), positive where p is left of a -> b in the polygon's turn.
  const auto turn = [&](int a, int b, int p) {
    return s * ((px[std::size_t(b)] - px[std::size_t(a)]) * (py[std::size_t(p)] - py[std::size_t(a)]) -
                (py[std::size_t(b)] - py[std::size_t(a)]) * (px[std::size_t(p)] - px[std::size_t(a)]));
  };
  // Only a reflex corner can lie inside a convex corner's triangle (of a polygon that does not cross
  // itself): the test looks at those alone, kept as a flag per corner, for the two neighbours of
  // each corner clipped anew. (Testing every corner took 1.5 s for a spiral of 4096.)
  std::vector<char> reflex(static_cast<std::size_t>(n));
  const auto flag = [&](std::size_t i) {
    const std::size_t m = left.size();
    reflex[std::size_t(left[i])] = !(turn(left[(i + m - 1) % m], left[i], left[(i + 1) % m]) > 0);
  };
  for (std::size_t i = 0; i < left.size(); ++i) flag(i);
  std::size_t at = 0;  // where the search for the next ear starts (after the last one clipped)
  // rule 0: an ear (convex, no reflex corner inside); 1: a convex corner; 2: any corner. Once no ear
  // is left (the polygon crosses itself) rule 0 is not tried again: a full round of failed tests
  // before every clip had taken 2 s for a random polygon of 4096 corners.
  for (int rule = 0; left.size() > 3;) {
    bool clipped = false;
    for (std::size_t tries = 0; tries < left.size() && !clipped; ++tries) {
      const std::size_t m = left.size();
      const int a = left[(at + m - 1) % m], b = left[at], d = left[(at + 1) % m];
      bool take = rule == 2 || !reflex[std::size_t(b)];
      for (std::size_t k = 0; rule == 0 && take && k < m; ++k) {
        const int p = left[k];
        if (!reflex[std::size_t(p)] || p == a || p == d) continue;
        const bool same_place = (px[std::size_t(p)] == px[std::size_t(a)] && py[std::size_t(p)] == py[std::size_t(a)]) ||
                                (px[std::size_t(p)] == px[std::size_t(d)] && py[std::size_t(p)] == py[std::size_t(d)]);
        if (!same_place && turn(a, b, p) >= 0 && turn(b, d, p) >= 0 && turn(d, a, p) >= 0) take = false;
      }
      if (!take) {
        at = (at + 1) % m;
        continue;
      }
      out.insert(out.end(), {c[a], c[b], c[d]});
      left.erase(left.begin() + static_cast<std::ptrdiff_t>(at));
      if (at == left.size()) at = 0;
      flag((at + left.size() - 1) % left.size());
      flag(at);
      clipped = true;
    }
    if (!clipped) ++rule;  // (rule 2 always clips)
  }
  out.insert(out.end(), {c[left[0]], c[left[1]], c[left[2]]});
}

// Each shape's faces (as many corners as the prescan counted, in the file's order) as triangles,
// one material each.
void triangulate_faces(const PreScan& scan, const std::vector<double>& v, std::vector<tinyobj::shape_t>& shapes,
                       const std::string& path) {
  std::size_t face = 0;
  for (tinyobj::shape_t& shape : shapes) {
    tinyobj::mesh_t& mesh = shape.mesh;
    std::vector<Corner> tris;
    std::vector<int> materials;
    std::size_t at = 0;
    for (std::size_t f = 0; f < mesh.material_ids.size(); ++f, ++face) {
      const int n = face < scan.face_corners.size() ? scan.face_corners[face] : 0;
      if (n < 3 || at + static_cast<std::size_t>(n) > mesh.indices.size()) fail(path, "cannot parse (its faces lost count)");
      const Corner* c = &mesh.indices[at];
      const std::size_t before = tris.size();
      if (n == 3) {
        tris.insert(tris.end(), {c[0], c[1], c[2]});
      } else if (n == 4) {
        // tinyobjloader's rule: the diagonal 0-2 where it is the shorter, else 1-3.
        const auto sq = [&](int i, int j) {
          if (c[i].vertex_index < 0 || c[j].vertex_index < 0 || 3 * std::size_t(std::max(c[i].vertex_index, c[j].vertex_index)) + 2 >= v.size())
            return 0.0;
          const double* a = &v[3 * std::size_t(c[i].vertex_index)];
          const double* b = &v[3 * std::size_t(c[j].vertex_index)];
          const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
          return dx * dx + dy * dy + dz * dz;
        };
        if (sq(0, 2) < sq(1, 3)) tris.insert(tris.end(), {c[0], c[1], c[2], c[0], c[2], c[3]});
        else tris.insert(tris.end(), {c[0], c[1], c[3], c[1], c[2], c[3]});
      } else {
        clip_ears(c, n, v, tris);
      }
      materials.insert(materials.end(), (tris.size() - before) / 3, mesh.material_ids[f]);
      at += static_cast<std::size_t>(n);
    }
    if (at != mesh.indices.size()) fail(path, "cannot parse (its faces lost count)");
    mesh.indices = std::move(tris);
    mesh.material_ids = std::move(materials);
    mesh.num_face_vertices.assign(mesh.material_ids.size(), 3);
  }
}

// The file as tinyobjloader reads it, after the checks it does not make (prescan) and with its
// warnings said (or made errors: a face that lost its indices).
struct ParsedObj {
  PreScan scan;
  fs::path dir;  // the OBJ's directory, which MTL files and textures are relative to
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::set<std::string> bad_kd;  // materials whose Kd was not a colour (MtlReader::bad_kd)
  std::size_t triangles = 0;
};

ParsedObj parse_obj(const std::string& path, WarningSink& warn) {
  ParsedObj obj;
  std::string text = read_whole_file(path);
  // A UTF-8 byte order mark would make the first line's keyword unknown to tinyobjloader.
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
  obj.scan = prescan(text, path);
  const PreScan& scan = obj.scan;
  if (scan.triangles > kMaxTriangles) fail(path, "more than 50 million triangles");
  if (scan.short_faces > 0) {
    warn.add(path + ": " + std::to_string(scan.short_faces) + " face" + (scan.short_faces == 1 ? "" : "s") +
             " with fewer than 3 corners skipped (the first at line " + std::to_string(scan.first_short_face_line) + ")");
  }
  blank_comments(text);

  obj.dir = fs::path(path).parent_path();
  if (obj.dir.empty()) obj.dir = ".";
  MtlReader mtl_reader(obj.dir);
  std::string tw, te;
  {
    MemoryBuffer buf(text);
    std::istream in(&buf);
    const bool ok = tinyobj::LoadObj(&obj.attrib, &obj.shapes, &obj.materials, &tw, &te, &in, &mtl_reader,
                                     /*triangulate=*/false, /*default_vcols_fallback=*/false);
    if (!ok) {
      const auto lines = split_lines(te);
      fail(path, lines.empty() ? std::string("cannot parse") : lines.front());
    }
  }
  std::string().swap(text);
  for (const std::string& line : split_lines(tw + te)) {
    // tinyobjloader drops polygons with bad indices with only a warning; a file that lost faces is
    // not the model its author made.
    if (line.find("invalid vertex index") != std::string::npos || line.find("out of bounds") != std::string::npos) {
      fail(path, "face index out of range (" + line + ")");
    }
    if (scan.short_faces > 0 && line.find("Degenerated face found") != std::string::npos) continue;  // (said above, with its line)
    warn.add(path + ": " + line);
  }
  for (const auto& m : obj.materials)
    if (mtl_reader.bad_kd(m.name)) obj.bad_kd.insert(m.name);

  const std::size_t nv = obj.attrib.vertices.size() / 3;
  for (std::size_t i = 0; i < nv; ++i) {
    if (!finite3(&obj.attrib.vertices[3 * i])) fail(path, "vertex " + std::to_string(i + 1) + " is not finite");
  }
  triangulate_faces(obj.scan, obj.attrib.vertices, obj.shapes, path);
  for (const auto& shape : obj.shapes) obj.triangles += shape.mesh.indices.size() / 3;
  if (obj.triangles == 0) fail(path, "no faces");
  if (obj.triangles > kMaxTriangles) fail(path, "more than 50 million triangles");
  if (obj.materials.size() > kMaxMaterials) fail(path, "more than " + std::to_string(kMaxMaterials) + " materials");
  return obj;
}

// The file's materials, in its order, with every texture file loaded at most once.
std::vector<Material> load_materials(const ParsedObj& obj, const std::string& path, WarningSink& warn) {
  std::vector<Material> materials;
  std::unordered_map<std::string, std::shared_ptr<const Texture>> texture_cache;
  std::size_t model_texels = 0;
  for (const auto& tm : obj.materials) {
    Material m;
    m.name = tm.name;
    m.diffuse = glm::vec3(tm.diffuse[0], tm.diffuse[1], tm.diffuse[2]);
    if (obj.bad_kd.count(tm.name) != 0) m.diffuse = Material{}.diffuse;  // (warned when the MTL was read)
    if (!std::isfinite(m.diffuse.x) || !std::isfinite(m.diffuse.y) || !std::isfinite(m.diffuse.z)) {
      warn.add(path + ": material '" + tm.name + "': Kd is not finite; using the default colour");
      m.diffuse = Material{}.diffuse;
    }
    if (!tm.diffuse_texname.empty()) {
      const std::string tex_path = resolve_texture(tm.diffuse_texname, obj.dir, obj.scan.mtllibs);
      auto [it, fresh] = texture_cache.try_emplace(tex_path);
      if (fresh) {
        try {
          it->second = std::make_shared<const Texture>(load_texture(tex_path, kMaxModelTexels - model_texels));
          model_texels += it->second->texels.size();
        } catch (const std::exception& e) {
          warn.add(path + ": material '" + tm.name + "': " + e.what() + "; using its Kd colour");
        }
      }
      m.texture = it->second;
    }
    materials.push_back(std::move(m));
  }
  return materials;
}

// The mesh of the file's triangles: one vertex per distinct corner (position, normal and texture
// coordinate indices), its position in double until the model's origin is known (`positions`,
// with the file's vertex of each for messages; place_positions).
// `materials` are the file's, and get the default material appended when a face has none.
struct MeshCorners {
  std::vector<glm::dvec3> positions;
  std::vector<std::size_t> position_vertex;
  // Vertices without a usable normal in the file (none given, zero or not finite), which get
  // computed ones once the positions are placed; the others keep theirs. (One face without normals
  // had made every normal a computed one.)
  std::vector<bool> computed_normal;
};
MeshCorners build_mesh(const ParsedObj& obj, const std::string& path, std::vector<Material>& materials, Mesh& mesh,
                       WarningSink& warn) {
  const tinyobj::attrib_t& attrib = obj.attrib;
  const std::size_t file_materials = obj.materials.size();
  const std::size_t nv = attrib.vertices.size() / 3, nn = attrib.normals.size() / 3, nt = attrib.texcoords.size() / 2;
  const auto default_material = [&]() -> uint16_t {
    if (materials.size() == file_materials) materials.push_back(Material{});
    return static_cast<uint16_t>(file_materials);
  };
  MeshCorners out;
  mesh.indices.reserve(3 * obj.triangles);
  mesh.triangle_material.reserve(obj.triangles);
  std::unordered_map<CornerKey, uint32_t, CornerKeyHash> corners;
  corners.reserve(std::min<std::size_t>(3 * obj.triangles, nv * 2 + 16));
  std::vector<bool>& computed_normal = out.computed_normal;
  bool bad_normals = false;
  std::size_t bad_uvs = 0, textured_without_uvs = 0;

  for (const auto& shape : obj.shapes) {
    const auto& idx = shape.mesh.indices;
    const std::size_t tris = idx.size() / 3;
    for (std::size_t t = 0; t < tris; ++t) {
      const int mat = t < shape.mesh.material_ids.size() ? shape.mesh.material_ids[t] : -1;
      const uint16_t material = mat >= 0 && static_cast<std::size_t>(mat) < file_materials ? static_cast<uint16_t>(mat)
                                                                                             : default_material();
      mesh.triangle_material.push_back(material);
      bool without_uvs = false;
      for (int c = 0; c < 3; ++c) {
        const tinyobj::index_t& ix = idx[3 * t + c];
        // Relative (negative) indices are already resolved by tinyobjloader; what is left must be in
        // range, which it does not check for triangles.
        if (ix.vertex_index < 0 || static_cast<std::size_t>(ix.vertex_index) >= nv) {
          fail(path, "face index out of range (position " + std::to_string(ix.vertex_index + 1) + " of " + std::to_string(nv) + ")");
        }
        if (ix.normal_index < -1 || (ix.normal_index >= 0 && static_cast<std::size_t>(ix.normal_index) >= nn)) {
          fail(path, "face index out of range (normal " + std::to_string(ix.normal_index + 1) + " of " + std::to_string(nn) + ")");
        }
        if (ix.texcoord_index < -1 || (ix.texcoord_index >= 0 && static_cast<std::size_t>(ix.texcoord_index) >= nt)) {
          fail(path, "face index out of range (texture coordinate " + std::to_string(ix.texcoord_index + 1) + " of " + std::to_string(nt) + ")");
        }
        without_uvs |= ix.texcoord_index < 0;
        const CornerKey key{ix.vertex_index, ix.normal_index, ix.texcoord_index};
        auto [it, fresh] = corners.try_emplace(key, static_cast<uint32_t>(out.positions.size()));
        if (fresh) {
          const double* p = &attrib.vertices[3 * static_cast<std::size_t>(ix.vertex_index)];
          out.positions.emplace_back(p[0], p[1], p[2]);
          out.position_vertex.push_back(static_cast<std::size_t>(ix.vertex_index));
          glm::vec3 n(0.0f);
          bool compute = true;
          if (ix.normal_index >= 0) {
            const double* q = &attrib.normals[3 * static_cast<std::size_t>(ix.normal_index)];
            n = glm::vec3(glm::dvec3(q[0], q[1], q[2]));
            if (!finite3(q)) bad_normals = true;
            compute = !(glm::dot(n, n) > 0.0f) || !std::isfinite(glm::dot(n, n));
          }
          mesh.normals.push_back(compute ? n : glm::normalize(n));
          computed_normal.push_back(compute);
          glm::vec2 uv(0.0f);
          if (ix.texcoord_index >= 0) {
            const double* q = &attrib.texcoords[2 * static_cast<std::size_t>(ix.texcoord_index)];
            uv = glm::vec2(glm::dvec2(q[0], q[1]));
            if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) {
              uv = glm::vec2(0.0f);
              ++bad_uvs;
            }
          }
          mesh.uvs.push_back(uv);
        }
        mesh.indices.push_back(it->second);
      }
      if (without_uvs && materials[material].texture) ++textured_without_uvs;
    }
  }
  if (bad_normals) warn.add(path + ": some normals are not finite; those vertices get normals computed from the faces");
  if (bad_uvs > 0) warn.add(path + ": " + std::to_string(bad_uvs) + " texture coordinates are not finite; replaced by (0, 0)");
  // (Drawn with the texel at (0, 0), as other renderers do; said, since it is seldom what was meant.)
  if (textured_without_uvs > 0) {
    warn.add(path + ": " + std::to_string(textured_without_uvs) + " face" + (textured_without_uvs == 1 ? "" : "s") +
             " of textured materials without texture coordinates; their corners take (0, 0)");
  }
  return out;
}

// The positions as floats, about an origin next to the model when it lies far out (kFarOrigin), and
// the normals the file did not give computed from them.
void place_positions(MeshCorners corners, const std::string& path, Model& model) {
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  for (const glm::dvec3& p : corners.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const glm::dvec3 centre = (lo + hi) * 0.5, extent = hi - lo;
  const double size = std::max({extent.x, extent.y, extent.z});
  if (glm::length(centre) > kFarOrigin * size) model.origin = centre;
  model.mesh.positions.reserve(corners.positions.size());
  for (std::size_t i = 0; i < corners.positions.size(); ++i) {
    const glm::vec3 p(corners.positions[i] - model.origin);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      fail(path, "vertex " + std::to_string(corners.position_vertex[i] + 1) + " is beyond the range of floats");
    }
    model.mesh.positions.push_back(p);
  }
  const std::vector<bool>& computed = corners.computed_normal;
  if (std::find(computed.begin(), computed.end(), true) != computed.end()) compute_vertex_normals(model.mesh, &computed);
}

}  // namespace

Model load_obj(const std::string& path, LoadWarnings* warnings) {
  WarningSink warn(warnings);
  const ParsedObj obj = parse_obj(path, warn);
  Model model;
  model.source = path;
  model.materials = load_materials(obj, path, warn);
  MeshCorners corners = build_mesh(obj, path, model.materials, model.mesh, warn);
  place_positions(std::move(corners), path, model);
  if (model.materials.empty()) model.materials.push_back(Material{});
  model.update_bounds();
  warn.finish();
  return model;
}

}  // namespace tr
