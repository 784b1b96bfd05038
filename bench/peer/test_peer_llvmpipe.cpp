// tilerast vs Mesa's llvmpipe on canonical scenes: the two renderers must draw the same picture
// (PSNR >= 30 dB and < 1% of pixels off by more than 8 levels in some channel), and a deliberately
// wrong pairing must break those thresholds, so the check can fail. Skipped when no llvmpipe.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "backend.h"
#include "gl_peer.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace {

constexpr int kThreads = 2;
constexpr double kMinPsnr = 30.0;
constexpr double kMaxShare = 0.01;
constexpr int kLevels = 8;

class PeerLlvmpipe : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tr::peer::configure_llvmpipe_env(kThreads);
    peer_ = tr::peer::GlPeer::create(&reason_).release();
  }
  static void TearDownTestSuite() {
    delete peer_;
    peer_ = nullptr;
  }
  void SetUp() override {
    if (peer_ == nullptr) GTEST_SKIP() << "llvmpipe peer unavailable: " << reason_;
  }

  // tilerast's frame `t_frame` vs llvmpipe's frame `g_frame` of a scene at width x height.
  static tr::peer::ImageDiff compare(const std::string& name, int width, int height, int t_frame, int g_frame) {
    const tr::SceneSpec* found = tr::find_scene(name);
    EXPECT_NE(found, nullptr) << name;
    tr::SceneSpec spec = *found;
    spec.width = width;
    spec.height = height;
    static tr::SceneBuilder builder;
    tr::Renderer renderer({tr::best_backend(), kThreads, 0});
    tr::RenderSettings settings;
    settings.shading = spec.shading;
    tr::Framebuffer fb(width, height);
    renderer.render(builder.build(spec, t_frame), settings, fb);
    peer_->render(builder.build(spec, g_frame), spec.shading, width, height);
    const std::vector<uint32_t> gl = peer_->read_pixels();
    const tr::ImageView v = fb.view();
    const tr::peer::ImageDiff d = tr::peer::compare_images(v.pixels, v.stride, gl.data(), width, width, height, kLevels);
    std::printf("  %s %dx%d tilerast frame %d vs llvmpipe frame %d: PSNR %.2f dB, %.4f%% of pixels > %d levels, max %d\n",
                name.c_str(), width, height, t_frame, g_frame, d.psnr_db, 100.0 * d.share_over, kLevels, d.max_diff);
    return d;
  }
  static bool agrees(const tr::peer::ImageDiff& d) { return d.psnr_db >= kMinPsnr && d.share_over < kMaxShare; }

  static tr::peer::GlPeer* peer_;
  static std::string reason_;
};

tr::peer::GlPeer* PeerLlvmpipe::peer_ = nullptr;
std::string PeerLlvmpipe::reason_;

std::string describe(const tr::peer::ImageDiff& d) {
  return "PSNR " + std::to_string(d.psnr_db) + " dB, " + std::to_string(100.0 * d.share_over) + "% of pixels > " +
         std::to_string(kLevels) + " levels (max diff " + std::to_string(d.max_diff) + ")";
}

TEST_F(PeerLlvmpipe, RendererIsLlvmpipe) { EXPECT_NE(peer_->renderer().find("llvmpipe"), std::string::npos); }

TEST_F(PeerLlvmpipe, Spot640x360Agrees) {
  for (int frame : {0, 30}) {
    const auto d = compare("spot-1080p", 640, 360, frame, frame);
    EXPECT_TRUE(agrees(d)) << "frame " << frame << ": " << describe(d);
  }
}

TEST_F(PeerLlvmpipe, Quads64Agrees) {
  const auto d = compare("quads-64", 640, 360, 0, 0);
  EXPECT_TRUE(agrees(d)) << describe(d);
}

TEST_F(PeerLlvmpipe, Bunny640x360Agrees) {
  const auto d = compare("bunny-1080p", 640, 360, 0, 0);
  EXPECT_TRUE(agrees(d)) << describe(d);
}

// The thresholds must be tight enough that a real mismatch breaks them: a model rotated 10 degrees
// against the other renderer's frame 0 is a wrong picture.
TEST_F(PeerLlvmpipe, WrongFrameFailsThresholds) {
  for (const char* name : {"spot-1080p", "bunny-1080p"}) {
    const auto d = compare(name, 640, 360, 10, 0);
    EXPECT_FALSE(agrees(d)) << name << " frame 10 vs frame 0 passed: " << describe(d);
  }
}

TEST_F(PeerLlvmpipe, CompareImagesBasics) {
  std::vector<uint32_t> a(16, tr::pack_rgba(10, 20, 30)), b = a;
  auto d = tr::peer::compare_images(a.data(), 4, b.data(), 4, 4, 4, kLevels);
  EXPECT_TRUE(std::isinf(d.psnr_db));
  EXPECT_EQ(d.pixels_over, 0u);
  b[5] = tr::pack_rgba(10, 29, 30);  // one pixel, one channel, 9 levels
  d = tr::peer::compare_images(a.data(), 4, b.data(), 4, 4, 4, kLevels);
  EXPECT_EQ(d.pixels_over, 1u);
  EXPECT_EQ(d.max_diff, 9);
  EXPECT_NEAR(d.psnr_db, 10.0 * std::log10(255.0 * 255.0 / (81.0 / 48.0)), 1e-9);
}

}  // namespace
