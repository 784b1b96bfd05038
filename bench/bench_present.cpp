// Console presenter: bytes per frame and encode time on a 240x134 frame sequence (a 1920x1080
// terminal with 8x16 cells shows 240x67 cells). The frames here are a synthetic turning shape, flat
// (only its edges change) or shaded (its whole inside changes): the encoder's two extremes, apart
// from the renderer. Present/spot-console (bench_scenes.cpp) encodes the renderer's real frames.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "present/console_presenter.h"

namespace tr {
namespace {

constexpr int kWidth = 240, kHeight = 134, kFrames = 90;

// A square turning about the view axis over a dark vignette. shaded: a gradient across it whose
// brightness follows its angle to a fixed light, so its whole inside changes every frame like a
// smooth-shaded lit model turning; otherwise it is one flat colour and only its edges change.
struct FrameSequence {
  std::vector<std::vector<uint32_t>> frames;
  explicit FrameSequence(bool shaded) {
    frames.resize(kFrames);
    for (int f = 0; f < kFrames; ++f) {
      std::vector<uint32_t>& px = frames[f];
      px.resize(std::size_t(kWidth) * kHeight);
      const double a = f * (2 * M_PI / kFrames);
      const double cx = kWidth * 0.5, cy = kHeight * 0.5, half = kHeight * 0.32;
      const double light = 0.55 + 0.45 * std::cos(a);
      for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
          const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
          const double u = dx * std::cos(a) + dy * std::sin(a), v = -dx * std::sin(a) + dy * std::cos(a);
          uint32_t c;
          if (std::abs(u) < half && std::abs(v) < half) {
            const double s = shaded ? light * (0.7 + 0.3 * u / half) : 0.8;
            c = pack_rgba(uint32_t(230 * s), uint32_t(150 * s), uint32_t(70 * s));
          } else {
            const double r = std::sqrt(dx * dx + 4 * dy * dy) / kWidth;
            const uint32_t g = uint32_t(40 * std::max(0.0, 1.0 - r));
            c = pack_rgba(g, g, g + 10);
          }
          px[std::size_t(y) * kWidth + x] = c;
        }
      }
    }
  }
  ImageView view(int f) const { return {frames[f % kFrames].data(), kWidth, kHeight, kWidth}; }
};

const FrameSequence& sequence(bool shaded) {
  static const FrameSequence flat_seq(false), shaded_seq(true);
  return shaded ? shaded_seq : flat_seq;
}

double naive_bytes_per_frame(const FrameSequence& seq, ColorMode mode) {
  ConsolePresenter::Options opt;
  opt.color = mode;
  ConsolePresenter p(opt);
  double total = 0;
  for (int f = 0; f < kFrames; ++f) total += double(p.naive_encode(seq.view(f)).size());
  return total / kFrames;
}

void run(benchmark::State& state, ColorMode mode, bool naive, bool full) {
  const FrameSequence& seq = sequence(state.range(0) != 0);
  ConsolePresenter::Options opt;
  opt.color = mode;
  opt.naive = naive;
  ConsolePresenter p(opt);
  p.encode(seq.view(kFrames - 1));  // the terminal shows the frame before the first one
  int f = 0;
  double bytes = 0, cells = 0;
  for (auto _ : state) {
    if (full) p.invalidate();
    const std::string_view out = p.encode(seq.view(f++));
    benchmark::DoNotOptimize(out.data());
    bytes += double(out.size());
    cells += double(p.last_stats().cells_changed);
  }
  state.counters["bytes/frame"] = benchmark::Counter(bytes, benchmark::Counter::kAvgIterations);
  state.counters["cells_changed/frame"] = benchmark::Counter(cells, benchmark::Counter::kAvgIterations);
  state.counters["naive_bytes/frame"] = naive_bytes_per_frame(seq, mode);
  state.counters["bytes/s"] =
      benchmark::Counter(bytes, benchmark::Counter::kIsRate, benchmark::Counter::kIs1000);
}

void BM_Diff(benchmark::State& s) { run(s, ColorMode::TrueColor, false, false); }
void BM_Diff256(benchmark::State& s) { run(s, ColorMode::Palette256, false, false); }
void BM_FullRedraw(benchmark::State& s) { run(s, ColorMode::TrueColor, false, true); }
void BM_Naive(benchmark::State& s) { run(s, ColorMode::TrueColor, true, false); }

// Arg: 0 flat colour, 1 smooth shading under a moving light.
BENCHMARK(BM_Diff)->Name("Present/EncodeDiff/240x134")->ArgName("shaded")->Arg(0)->Arg(1);
BENCHMARK(BM_Diff256)->Name("Present/EncodeDiff256/240x134")->ArgName("shaded")->Arg(0)->Arg(1);
BENCHMARK(BM_FullRedraw)->Name("Present/EncodeFullRedraw/240x134")->ArgName("shaded")->Arg(1);
BENCHMARK(BM_Naive)->Name("Present/EncodeNaive/240x134")->ArgName("shaded")->Arg(1);

}  // namespace
}  // namespace tr
