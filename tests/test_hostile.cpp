// Hostile input: stated limits refused with clear errors (frame size, texture memory, files that
// are not regular files), regressions of what the fuzzers found, and determinism under load.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/framebuffer.h"
#include "present/console_presenter.h"
#include "present/png_writer.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/obj_loader.h"
#include "scene/texture.h"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TILERAST_HOSTILE_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define TILERAST_HOSTILE_SANITIZED 1
#endif
#endif
#ifndef TILERAST_HOSTILE_SANITIZED
#define TILERAST_HOSTILE_SANITIZED 0
#endif

namespace tr {
namespace {

namespace fs = std::filesystem;

struct Scratch {
  fs::path dir;
  Scratch() {
    dir = fs::temp_directory_path() / ("tilerast_hostile_" + std::to_string(::getpid()) + "_" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name, std::ios::binary) << text;
    return (dir / name).string();
  }
};

constexpr const char* kTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

TEST(HostileLimits, FrameSideBeyond8192IsRefusedWithTheLimit) {
  for (const auto& [w, h] : {std::pair{8193, 1}, {1, 8193}, {0, 10}, {10, -1}, {INT_MAX, INT_MAX}}) {
    try {
      Framebuffer fb(w, h);
      ADD_FAILURE() << w << "x" << h << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("8192x8192"), std::string::npos) << e.what();
    }
  }
  Framebuffer ok(8192, 1);
  EXPECT_EQ(ok.width(), 8192);
}

TEST(HostileLimits, TextureBeyondTheModelsBudgetIsRefusedBeforeDecoding) {
  Scratch s;
  const uint32_t px[4] = {pack_rgba(1, 2, 3), pack_rgba(4, 5, 6), pack_rgba(7, 8, 9), pack_rgba(1, 1, 1)};
  const std::string path = (s.dir / "t.png").string();
  write_png(path, ImageView{px, 2, 2, 2});
  EXPECT_EQ(load_texture(path, 4).texels.size(), 4u);
  try {
    load_texture(path, 3);
    ADD_FAILURE() << "loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("texture memory"), std::string::npos) << e.what();
  }
}

// A FIFO, a terminal or /dev/zero named as the model, MTL or texture would block or never end.
TEST(HostileLimits, FilesThatAreNotRegularAreRefused) {
  Scratch s;
  const std::string fifo = (s.dir / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(load_obj("/dev/zero"), std::runtime_error);
  EXPECT_THROW(load_obj(fifo), std::runtime_error);
  EXPECT_THROW(load_texture(fifo), std::runtime_error);
  s.write("m.mtl", "newmtl a\nmap_Kd fifo\nnewmtl b\nmap_Kd /dev/zero\n");
  const auto start = std::chrono::steady_clock::now();
  LoadWarnings w;
  const Model m = load_obj(s.write("t.obj", "mtllib fifo\nmtllib /dev/zero\nmtllib m.mtl\n" + std::string(kTriangle) +
                                                "usemtl a\nf 1 2 3\nusemtl b\nf 1 2 3\n"),
                           &w);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_EQ(m.mesh.triangle_count(), 2u);
  std::string all;
  for (const std::string& line : w.messages) all += line + "\n";
  EXPECT_NE(all.find("not a regular file"), std::string::npos) << all;
}

// Found by fuzz_frame (fuzz/corpus/frame/crash-nan-aspect-glm-assert): a NaN aspect ratio hit
// glm::perspectiveRH_NO's assert, an abort in every build without NDEBUG.
TEST(HostileRegressions, CameraWithNanAspectRendersNothingInsteadOfAborting) {
  Model m;
  m.mesh.positions = {{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}};
  m.mesh.normals.assign(3, glm::vec3(0, 0, 1));
  m.mesh.uvs.assign(3, glm::vec2(0));
  m.mesh.indices = {0, 1, 2};
  m.mesh.triangle_material = {0};
  m.materials.push_back(Material{});
  m.update_bounds();
  for (float aspect : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::epsilon(), 0.0f,
                       std::numeric_limits<float>::infinity()}) {
    Scene s;
    s.camera.set_perspective(60.0f, aspect, 0.1f, 100.0f);
    s.instances.push_back(ModelInstance{&m, {}, {}});
    Framebuffer fb(16, 16);
    Renderer r;
    r.render(s, RenderSettings{}, fb);
    if (std::isnan(aspect)) {
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) ASSERT_EQ(fb.pixel(x, y), s.clear_color);
    }
  }
}

// HUD text placed near INT_MAX columns: the column counter overflowed (undefined behaviour).
TEST(HostileRegressions, HudTextFarOffTheGridIsClippedWithoutOverflow) {
  ConsolePresenter p;
  const uint32_t px[4] = {};
  p.draw_text(INT_MAX - 2, 0, "abcdefgh", pack_rgba(255, 255, 255), 0);
  p.draw_text(INT_MIN, INT_MIN, "abcdefgh", pack_rgba(255, 255, 255), 0);
  p.draw_text(-3, 0, "abcd", pack_rgba(255, 255, 255), 0);
  const std::string_view out = p.encode(ImageView{px, 2, 2, 2});
  EXPECT_NE(out.find('d'), std::string_view::npos);
  EXPECT_EQ(out.find('a'), std::string_view::npos);
}

// ---- determinism under load ---------------------------------------------------------------

uint64_t frame_hash(const Framebuffer& fb) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (int y = 0; y < fb.height(); ++y) {
    mix(fb.color_row(y), sizeof(uint32_t) * fb.width());
    mix(fb.depth_row(y), sizeof(float) * fb.width());
  }
  return h;
}

// 1,000 frames of spot at a reduced size on 2 threads while another thread keeps a core busy
// (so workers are preempted and tiles are taken in other orders) hash the same as on 1 thread.
TEST(HostileDeterminism, TwoThreadsUnderLoadMatchOneThread) {
  const int frames = TILERAST_HOSTILE_SANITIZED ? 60 : 1000;
  SceneBuilder builder;
  const SceneSpec* spec = find_scene("spot-console");
  ASSERT_NE(spec, nullptr);
  SceneSpec small = *spec;
  small.width = 120;
  small.height = 67;

  std::vector<uint64_t> one(frames);
  {
    Renderer r(RendererConfig{best_backend(), 1, 0});
    Framebuffer fb(small.width, small.height);
    for (int k = 0; k < frames; ++k) {
      r.render(builder.build(small, k % 360), RenderSettings{}, fb);
      one[k] = frame_hash(fb);
    }
  }
  std::atomic<bool> stop{false};
  std::thread burner([&] {
    volatile uint64_t x = 0;
    while (!stop.load(std::memory_order_relaxed)) x = x * 6364136223846793005ull + 1;
  });
  int mismatches = 0, first = -1;
  {
    Renderer r(RendererConfig{best_backend(), 2, 16});
    Framebuffer fb(small.width, small.height);
    for (int k = 0; k < frames; ++k) {
      r.render(builder.build(small, k % 360), RenderSettings{}, fb);
      if (frame_hash(fb) != one[k] && mismatches++ == 0) first = k;
    }
  }
  stop = true;
  burner.join();
  EXPECT_EQ(mismatches, 0) << "first differing frame " << first;
}

}  // namespace
}  // namespace tr
