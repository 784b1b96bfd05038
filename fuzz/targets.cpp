#include "targets.h"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "../tests/terminal_model.h"
#include "backend.h"
#include "present/console_presenter.h"
#include "renderer.h"
#include "scene/obj_loader.h"
#include "scene/texture.h"

namespace tr::fuzz {

namespace {

[[noreturn]] void fail(const std::string& why) {
  std::fprintf(stderr, "tilerast fuzz: %s\n", why.c_str());
  std::fflush(stderr);
  std::abort();
}

// Reads the input front to back; past the end every read is 0, so any prefix is a valid input.
class Bytes {
 public:
  Bytes(const uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  bool empty() const { return i_ >= n_; }
  uint8_t u8() { return i_ < n_ ? d_[i_++] : 0; }
  uint16_t u16() { return static_cast<uint16_t>(u8() | (u8() << 8)); }
  uint32_t u32() { return u16() | (static_cast<uint32_t>(u16()) << 16); }
  bool flag() { return u8() & 1; }
  int range(int lo, int hi) { return lo + static_cast<int>(u16() % static_cast<uint32_t>(hi - lo + 1)); }
  // Mostly ordinary values near `typical`, often the values that break geometry code.
  float f32(float typical = 1.0f) {
    static const float kSpecial[] = {0.0f, -0.0f, 1.0f, -1.0f, 0.5f, 2.5f, 0.1f, 100.0f,
                                     std::numeric_limits<float>::quiet_NaN(),
                                     std::numeric_limits<float>::infinity(),
                                     -std::numeric_limits<float>::infinity(),
                                     1e30f, -1e30f, 1e-30f, std::numeric_limits<float>::denorm_min(),
                                     -std::numeric_limits<float>::denorm_min(),
                                     std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest(),
                                     std::numeric_limits<float>::min(), 1e7f, 16777217.0f, 8388608.5f};
    const uint8_t kind = u8();
    if (kind < 160) return typical * (static_cast<float>(static_cast<int16_t>(u16())) / 8192.0f);
    if (kind < 224) return kSpecial[u8() % (sizeof(kSpecial) / sizeof(kSpecial[0]))];
    return std::bit_cast<float>(u32());
  }
  glm::vec3 vec3(float typical = 1.0f) {
    const float x = f32(typical), y = f32(typical);
    return {x, y, f32(typical)};
  }

 private:
  const uint8_t* d_;
  std::size_t n_, i_ = 0;
};

// ---------------------------------------------------------------------------------------------
// OBJ + MTL

const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(base && *base ? base : "/tmp") /
                              ("tilerast-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

void write_file(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) fail("cannot write " + p.string());
}

}  // namespace

void obj_loader(const uint8_t* data, std::size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kMtl = "\n#---mtl\n", kTex = "\n#---tex\n";
  std::string_view obj = all, mtl, tex;
  if (const std::size_t t = obj.find(kTex); t != std::string_view::npos) {
    tex = obj.substr(t + kTex.size());
    obj = obj.substr(0, t);
  }
  if (const std::size_t m = obj.find(kMtl); m != std::string_view::npos) {
    mtl = obj.substr(m + kMtl.size());
    obj = obj.substr(0, m);
  }
  const std::filesystem::path& dir = scratch_dir();
  write_file(dir / "a.obj", obj);
  write_file(dir / "a.mtl", mtl);
  write_file(dir / "t.png", tex);
  LoadWarnings warnings;
  try {
    const Model m = load_obj((dir / "a.obj").string(), &warnings);
    // What the loader promises the renderer.
    if (m.mesh.triangle_count() == 0) fail("loaded a model without triangles");
    if (m.materials.empty()) fail("loaded a model without materials");
    const std::size_t nv = m.mesh.vertex_count();
    if (m.mesh.normals.size() != nv || m.mesh.uvs.size() != nv) fail("attribute arrays differ in length");
    if (m.mesh.triangle_material.size() != m.mesh.triangle_count()) fail("triangle materials missing");
    for (uint32_t i : m.mesh.indices)
      if (i >= nv) fail("index out of range");
    for (uint16_t mat : m.mesh.triangle_material)
      if (mat >= m.materials.size()) fail("material index out of range");
    for (std::size_t i = 0; i < nv; ++i) {
      const glm::vec3 p = m.mesh.positions[i], n = m.mesh.normals[i];
      const glm::vec2 uv = m.mesh.uvs[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) fail("non-finite position");
      if (!std::isfinite(n.x) || !std::isfinite(n.y) || !std::isfinite(n.z)) fail("non-finite normal");
      if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) fail("non-finite uv");
    }
    for (const Material& mat : m.materials) {
      if (!mat.texture) continue;
      const Texture& t = *mat.texture;
      if (t.width < 1 || t.height < 1 || t.texels.size() != std::size_t(t.width) * std::size_t(t.height))
        fail("texture with inconsistent size");
    }
    if (warnings.messages.size() > 16) fail("more than 16 warning lines");
  } catch (const std::runtime_error&) {
    // A clear error is the right answer to a bad file.
  }
}

// ---------------------------------------------------------------------------------------------
// The frame

namespace {

struct FrameInput {
  Model model;
  Scene scenes[2];
  RenderSettings settings;
  int width = 1, height = 1;
  bool overdraw = false;
};

void decode_camera(Bytes& in, Camera& cam, int width, int height) {
  const float aspect = in.flag() ? in.f32() : float(width) / float(height);
  const glm::vec3 eye = in.flag() ? in.vec3(3.0f) : glm::vec3(0.0f, 0.0f, 2.5f);
  const glm::vec3 target = in.flag() ? in.vec3() : glm::vec3(0.0f);
  const glm::vec3 up = in.flag() ? in.vec3() : glm::vec3(0.0f, 1.0f, 0.0f);
  cam.look_at(eye, target, up);
  const float near = in.flag() ? in.f32(0.1f) : 0.1f;
  const float far = in.flag() ? in.f32(100.0f) : 100.0f;
  if (in.flag()) cam.set_orthographic(in.flag() ? in.f32(2.0f) : 2.0f, aspect, near, far);
  else cam.set_perspective(in.flag() ? in.f32(60.0f) : 60.0f, aspect, near, far);
}

std::shared_ptr<const Texture> decode_texture(Bytes& in) {
  auto t = std::make_shared<Texture>();
  t->width = in.range(1, 19);
  t->height = in.range(1, 19);
  t->source = "fuzz";
  for (int i = 0; i < t->width * t->height; ++i) t->texels.push_back(in.u32());
  return t;
}

void decode_frame(Bytes& in, FrameInput& f) {
  // Small frames are the common case (fast); any size up to 512 x 512 is reachable.
  const int size_kind = in.u8() % 4;
  const int max_side = size_kind == 0 ? 8 : size_kind == 1 ? 64 : size_kind == 2 ? 160 : 512;
  f.width = in.range(1, max_side);
  f.height = in.range(1, max_side);

  static constexpr ShadingMode kModes[] = {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong};
  static constexpr PrimitiveMode kPrims[] = {PrimitiveMode::Triangles, PrimitiveMode::Triangles, PrimitiveMode::Wireframe,
                                             PrimitiveMode::Points};
  static constexpr CullMode kCulls[] = {CullMode::None, CullMode::Back, CullMode::Front};
  f.settings.shading = kModes[in.u8() % 4];
  f.settings.primitives = kPrims[in.u8() % 4];
  f.settings.cull = kCulls[in.u8() % 3];
  f.settings.bilinear = in.flag();
  f.overdraw = in.flag();

  // Materials (one or two, maybe textured).
  const int materials = in.range(1, 2);
  for (int i = 0; i < materials; ++i) {
    Material m;
    m.diffuse = in.flag() ? in.vec3() : glm::vec3(0.8f, 0.7f, 0.6f);
    if (in.flag()) m.texture = decode_texture(in);
    f.model.materials.push_back(std::move(m));
  }

  // The soup: vertices anywhere (scaled around the default view), triangles over them.
  Mesh& mesh = f.model.mesh;
  const int vertices = in.range(3, 48);
  const float spread = in.flag() ? in.f32(2.0f) : 1.5f;
  for (int i = 0; i < vertices; ++i) {
    mesh.positions.push_back(in.vec3(spread));
    mesh.normals.push_back(in.flag() ? in.vec3() : glm::vec3(0.0f, 0.0f, 1.0f));
    mesh.uvs.push_back(in.flag() ? glm::vec2(in.f32(), in.f32()) : glm::vec2(0.25f, 0.75f));
  }
  const int triangles = in.range(1, 64);
  for (int t = 0; t < triangles; ++t) {
    for (int c = 0; c < 3; ++c) mesh.indices.push_back(in.u8() % vertices);
    mesh.triangle_material.push_back(static_cast<uint16_t>(in.u8() % materials));
  }
  f.model.update_bounds();

  // Two frames (two cameras, two placements): the second reuses the framebuffer of the first.
  for (Scene& s : f.scenes) {
    decode_camera(in, s.camera, f.width, f.height);
    s.clear_color = in.flag() ? in.u32() : pack_rgba(25, 25, 25);
    s.lights.ambient = in.flag() ? in.vec3(0.2f) : glm::vec3(0.2f);
    const int dirs = in.u8() % (kMaxLights + 1), points = in.u8() % 4;
    for (int i = 0; i < dirs; ++i) s.lights.directional.push_back({in.vec3(), in.vec3(), in.f32()});
    for (int i = 0; i < points; ++i) s.lights.point.push_back({in.vec3(2.0f), in.vec3(), in.f32()});
    const int instances = in.range(1, 2);
    for (int i = 0; i < instances; ++i) {
      ModelInstance inst;
      inst.model = &f.model;
      if (in.flag()) {
        inst.transform.translation = in.vec3();
        inst.transform.rotation_deg = in.vec3(180.0f);
        inst.transform.scale = in.flag() ? in.vec3() : glm::vec3(1.0f);
      }
      if (in.u8() < 32) {
        Material m;
        m.diffuse = in.vec3();
        if (in.flag()) m.texture = decode_texture(in);
        inst.material_override = std::move(m);
      }
      s.instances.push_back(std::move(inst));
    }
  }
}

struct Config {
  Backend backend;
  int threads, tile;
};

Renderer& renderer_for(const Config& c) {
  // One renderer per backend and thread count, kept across inputs (thread arenas are not free).
  static std::unique_ptr<Renderer> renderers[4][4];
  auto& r = renderers[static_cast<int>(c.backend)][c.threads];
  if (!r) r = std::make_unique<Renderer>(RendererConfig{c.backend, c.threads, 0});
  r->set_tile_size(c.tile);
  return *r;
}

// Colour, depth (as bits) and overdraw of the visible pixels.
void expect_same(const Framebuffer& ref, const Framebuffer& fb, const Config& c, int frame_no) {
  for (int y = 0; y < ref.height(); ++y) {
    const bool colour = std::memcmp(ref.color_row(y), fb.color_row(y), sizeof(uint32_t) * ref.width()) == 0;
    const bool depth = std::memcmp(ref.depth_row(y), fb.depth_row(y), sizeof(float) * ref.width()) == 0;
    bool overdraw = true;
    if (ref.overdraw_enabled())
      for (int x = 0; x < ref.width(); ++x) overdraw = overdraw && ref.overdraw(x, y) == fb.overdraw(x, y);
    if (!colour || !depth || !overdraw) {
      int x = 0;
      while (x < ref.width() && ref.pixel(x, y) == fb.pixel(x, y) &&
             std::bit_cast<uint32_t>(ref.depth(x, y)) == std::bit_cast<uint32_t>(fb.depth(x, y)) &&
             (!ref.overdraw_enabled() || ref.overdraw(x, y) == fb.overdraw(x, y)))
        ++x;
      char msg[256];
      std::snprintf(msg, sizeof msg,
                    "%s, %d threads, tile %d, frame %d (%dx%d): pixel (%d, %d) colour %08x depth %a, scalar %08x depth %a",
                    backend_name(c.backend), c.threads, c.tile, frame_no, ref.width(), ref.height(), x, y,
                    x < ref.width() ? fb.pixel(x, y) : 0u, x < ref.width() ? double(fb.depth(x, y)) : 0.0,
                    x < ref.width() ? ref.pixel(x, y) : 0u, x < ref.width() ? double(ref.depth(x, y)) : 0.0);
      fail(std::string("backend differs from the scalar reference: ") + msg);
    }
  }
}

}  // namespace

void frame(const uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  FrameInput f;
  decode_frame(in, f);
  static constexpr int kTiles[] = {0, 16, 32, 64, 128};
  std::vector<Config> configs;
  for (Backend b : supported_backends()) {
    const int threads = 1 + in.u8() % 3;
    configs.push_back({b, threads, kTiles[in.u8() % 5]});
  }

  Framebuffer ref[2];
  for (int k = 0; k < 2; ++k) {
    ref[k].resize(f.width, f.height);
    ref[k].enable_overdraw(f.overdraw);
    FrameStats stats;
    renderer_for({Backend::Scalar, 1, 64}).render(f.scenes[k], f.settings, ref[k], &stats);
  }
  for (const Config& c : configs) {
    Framebuffer fb(f.width, f.height);
    fb.enable_overdraw(f.overdraw);
    for (int k = 0; k < 2; ++k) {
      FrameStats stats;
      renderer_for(c).render(f.scenes[k], f.settings, fb, &stats);
      expect_same(ref[k], fb, c, k);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// The presenter

namespace {

constexpr int kModelCols = 160, kModelRows = 64;

using test::ModelCell;
using test::ModelColor;
using test::TerminalModel;

ModelColor expected_color(uint32_t rgba, ColorMode mode) {
  return mode == ColorMode::Palette256 ? ModelColor::index(nearest_xterm256(rgba)) : ModelColor::rgb(rgba);
}

struct TextRun {
  int col, row;
  std::string text;
  uint32_t fg, bg;
  std::vector<uint32_t> cells;  // what each cell from col on shows (text_cells)
};

// What ConsolePresenter::draw_text's header promises, worked out here on its own: a cell a
// character of the UTF-8 text, and a '?' cell for each byte that starts no well-formed sequence
// (RFC 3629: no overlong form, no surrogate, nothing past U+10FFFF); a character shows as itself
// if it is printable ASCII, or with half blocks one of the one-cell letters listed there, else '?'.
std::vector<uint32_t> text_cells(const std::string& text, bool half) {
  static constexpr uint32_t kLetters[][2] = {{0xa0, 0xac},   {0xae, 0x24f},  {0x386, 0x386}, {0x388, 0x38a}, {0x38c, 0x38c},
                                            {0x38e, 0x3a1}, {0x3a3, 0x3ce}, {0x400, 0x482}, {0x48a, 0x4ff}};
  std::vector<uint32_t> cells;
  for (std::size_t i = 0; i < text.size();) {
    const unsigned b = static_cast<unsigned char>(text[i]);
    const int more = b < 0x80 ? 0 : (b & 0xe0) == 0xc0 ? 1 : (b & 0xf0) == 0xe0 ? 2 : (b & 0xf8) == 0xf0 ? 3 : -1;
    uint32_t cp = more == 0 ? b : more == 1 ? (b & 0x1f) : more == 2 ? (b & 0x0f) : (b & 0x07);
    bool ok = more >= 0 && i + std::size_t(more) < text.size();
    for (int k = 1; ok && k <= more; ++k) {
      const unsigned c = static_cast<unsigned char>(text[i + std::size_t(k)]);
      ok = (c & 0xc0) == 0x80;
      cp = (cp << 6) | (c & 0x3f);
    }
    const uint32_t least = more == 1 ? 0x80 : more == 2 ? 0x800 : more == 3 ? 0x10000 : 0;
    ok = ok && cp >= least && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    if (!ok) {
      cells.push_back('?');
      ++i;
      continue;
    }
    bool shown = cp >= 0x20 && cp < 0x7f;
    for (const auto& r : kLetters) shown = shown || (half && cp >= r[0] && cp <= r[1]);
    cells.push_back(shown ? cp : '?');
    i += std::size_t(more) + 1;
  }
  return cells;
}

// The cell the terminal must show at (c, r) after this frame; false with a reason if it does not.
void check_screen(const TerminalModel& model, const std::vector<uint32_t>& img, int w, int h,
                  const ConsolePresenter::Options& opt, const std::vector<TextRun>& texts, int frame_no) {
  if (!model.ok()) fail("presenter frame " + std::to_string(frame_no) + ": terminal model: " + model.error());
  if (!model.idle()) fail("presenter frame " + std::to_string(frame_no) + ": stream ends inside a sequence");
  const bool half = opt.glyph == Glyph::HalfBlock;
  const int rows = half ? (h + 1) / 2 : h;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < w; ++c) {
      const ModelCell& cell = model.cell(c, r);
      const TextRun* over = nullptr;
      int over_at = 0;
      for (const TextRun& t : texts) {
        const long long i = static_cast<long long>(c) - t.col;
        if (t.row == r && i >= 0 && i < static_cast<long long>(t.cells.size())) {
          over = &t;
          over_at = static_cast<int>(i);
        }
      }
      bool ok;
      if (over) {
        const uint32_t cp = over->cells[std::size_t(over_at)];
        const ModelColor bg = expected_color(over->bg, opt.color);
        ok = cell.bg == bg && ((cell.cp == cp && (cp == ' ' || cell.fg == expected_color(over->fg, opt.color))) ||
                               (cp == ' ' && cell.cp == 0x2580 && cell.fg == bg));  // looks the same
      } else {
        const uint32_t top = half ? img[std::size_t(2 * r) * w + c] : img[std::size_t(r) * w + c];
        const uint32_t bottom = !half ? top : 2 * r + 1 < h ? img[std::size_t(2 * r + 1) * w + c] : opt.clear_color;
        const ModelColor fg = expected_color(top, opt.color), bg = expected_color(bottom, opt.color);
        // Equal pixels: a space, or a half block in one colour (it looks the same).
        if (fg == bg) ok = cell.bg == bg && (cell.cp == ' ' || (cell.cp == 0x2580 && cell.fg == fg));
        else ok = cell.cp == 0x2580 && cell.fg == fg && cell.bg == bg;
      }
      if (!ok) {
        fail("presenter frame " + std::to_string(frame_no) + " (" + std::to_string(w) + "x" + std::to_string(h) +
             "): cell (" + std::to_string(c) + ", " + std::to_string(r) + ") shows U+" + std::to_string(cell.cp) +
             " fg " + std::to_string(cell.fg.kind) + ":" + std::to_string(cell.fg.value) + " bg " +
             std::to_string(cell.bg.kind) + ":" + std::to_string(cell.bg.value) + (over ? " under text" : ""));
      }
    }
  }
}

}  // namespace

void presenter(const uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  ConsolePresenter::Options opt;
  opt.color = in.flag() ? ColorMode::Palette256 : ColorMode::TrueColor;
  opt.glyph = in.flag() ? Glyph::Space : Glyph::HalfBlock;
  const uint32_t clear = in.u32();
  opt.clear_color = clear & 0x00ffffffu;
  opt.status_requests = (clear >> 31) != 0;  // (a bit the colour does not use: the corpus reads as before)
  opt.naive = in.u8() < 32;
  ConsolePresenter p(opt);
  std::unique_ptr<TerminalModel> model = std::make_unique<TerminalModel>(kModelCols, kModelRows);
  std::vector<uint32_t> img;
  int w = 0, h = 0;
  for (int frame_no = 0; frame_no < 24 && !in.empty(); ++frame_no) {
    const uint8_t op = in.u8();
    if (op & 1 || w == 0) {  // a new size (the terminal was resized)
      w = in.range(1, kModelCols);
      h = in.range(1, p.options().glyph == Glyph::HalfBlock ? 2 * kModelRows : kModelRows);
      img.assign(std::size_t(w) * h, 0);
    }
    if (op & 2) {
      const ColorMode mode = in.flag() ? ColorMode::Palette256 : ColorMode::TrueColor;
      p.set_color_mode(mode);
      const Glyph glyph = in.flag() ? Glyph::Space : Glyph::HalfBlock;
      p.set_glyph(glyph);
      if (glyph == Glyph::Space) h = std::min(h, kModelRows);
      img.resize(std::size_t(w) * h);
      p.set_naive(in.u8() < 32);
      p.set_clear_color(in.u32() & 0x00ffffffu);
    }
    if (op & 4) {  // the screen was lost (SIGCONT, outside output)
      p.invalidate();
      model = std::make_unique<TerminalModel>(kModelCols, kModelRows);
    }
    // Pixels: a small palette, so that cells repeat and runs form, with random rectangles.
    uint32_t palette[4];
    for (uint32_t& c : palette) c = in.u32() & 0x00ffffffu;
    const int rects = in.u8() % 8;
    for (int k = 0; k < rects; ++k) {
      const int x0 = in.range(0, w - 1), y0 = in.range(0, h - 1);
      const int x1 = in.range(x0, w - 1), y1 = in.range(y0, h - 1);
      const uint32_t colour = in.flag() ? palette[in.u8() % 4] : in.u32() & 0x00ffffffu;
      const bool noise = in.u8() < 64;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) img[std::size_t(y) * w + x] = noise ? palette[(x * 7 + y * 13) % 4] : colour;
    }
    // The alpha byte is not part of what the terminal shows.
    for (uint32_t& px : img) px = (px & 0x00ffffffu) | (in.u8() < 8 ? 0 : 0xff000000u);
    std::vector<TextRun> texts;
    const int runs = in.u8() % 4;
    for (int k = 0; k < runs; ++k) {
      TextRun t;
      const bool wild = in.u8() < 32;  // anywhere at all, also far off the grid
      t.col = wild ? static_cast<int>(in.u32()) : in.range(-4, w + 4);
      t.row = wild ? static_cast<int>(in.u32()) : in.range(-2, h / 2 + 2);
      const int len = in.u8() % 24;
      // Bytes, and whole characters of several UTF-8 lengths and widths (a letter, CJK, a
      // combining mark, the soft hyphen, a Cyrillic letter, an emoji), which random bytes rarely are.
      static constexpr std::string_view kPieces[] = {"\xc3\xb1", "\xe6\x97\xa5", "\xcc\x81", "\xc2\xad",
                                                     "\xd0\x96", "\xf0\x9f\x98\x80"};
      for (int i = 0; i < len; ++i) {
        const uint8_t b = in.u8();
        if (b >= 0xf0 && (b & 0x0f) < std::size(kPieces)) t.text += kPieces[b & 0x0f];
        else t.text.push_back(static_cast<char>(b));
      }
      t.fg = in.u32() & 0x00ffffffu;
      t.bg = in.u32() & 0x00ffffffu;
      p.draw_text(t.col, t.row, t.text, t.fg, t.bg);
      t.cells = text_cells(t.text, p.options().glyph == Glyph::HalfBlock);
      texts.push_back(std::move(t));
    }
    const ImageView view{img.data(), w, h, w};
    model->reset_counters();
    const std::string_view bytes = p.encode(view);
    model->feed(bytes);
    // (A frame with no cell to change sends nothing at all.)
    if (bytes.empty() ? p.last_stats().cells_changed != 0 : model->sync_begins() != 1 || model->sync_ends() != 1)
      fail("presenter frame " + std::to_string(frame_no) + ": not wrapped in one synchronized update");
    // With status requests, one after the update's end; without, none.
    const bool request_last = bytes.size() >= 4 && bytes.substr(bytes.size() - 4) == "\x1b[5n";
    if (model->status_requests() != (opt.status_requests && !bytes.empty() ? 1 : 0) ||
        (model->status_requests() == 1 && !request_last))
      fail("presenter frame " + std::to_string(frame_no) + ": not one status request at its end");
    check_screen(*model, img, w, h, p.options(), texts, frame_no);
  }
}

}  // namespace tr::fuzz
