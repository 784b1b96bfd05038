// `tilerast demo`: models turning in the terminal, with an orbit camera, a HUD and live switches
// (shading, projection, backend, threads). Frame k+1 renders while frame k is written.
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "commands.h"
#include "options.h"
#include "present/console_presenter.h"
#include "present/png_writer.h"
#include "present/terminal.h"
#include "present/terminal_flow.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"

namespace tr::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct DemoOptions {
  std::vector<std::string> models;
  int fps = 60, frames = 0;
  std::string hud = "on", dump_last_frame, color = "auto", glyph = "auto", size;
  bool hold = false;
  double distance = kCanonicalDistance;  // where the camera starts (+ and - zoom from there)
  CommonOptions common;
};

constexpr float kMinDistance = 0.6f, kMaxDistance = 20.0f;
constexpr float kKeyStepDeg = 5.0f, kDragStepDeg = 3.0f, kZoomStep = 1.1f;
constexpr int kOutFd = 1;
constexpr uint32_t kHudFg = pack_rgba(240, 240, 240), kHudBg = pack_rgba(0, 0, 0);
// Shown when the terminal size cannot be read (stdout is a file or a pipe) and --size is absent.
constexpr int kFallbackCols = 80, kFallbackRows = 24;

const char* const kDefaultModels[] = {"spot/spot.obj", "cow.obj", "stanford-bunny.obj", "suzanne.obj", "teapot.obj"};

// The `m` cycle: four shadings of filled triangles, then wireframe.
constexpr int kLookCount = 5;
const char* const kLookNames[kLookCount] = {"unlit", "flat", "gouraud", "phong", "wireframe"};
void apply_look(int look, RenderSettings& s) {
  static const ShadingMode shading[] = {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong};
  if (look == 4) {
    s.primitives = PrimitiveMode::Wireframe;
  } else {
    s.primitives = PrimitiveMode::Triangles;
    s.shading = shading[look];
  }
}
const char* look_name(const RenderSettings& s) {
  if (s.primitives == PrimitiveMode::Wireframe) return "wireframe";
  if (s.primitives == PrimitiveMode::Points) return "points";
  return shading_name(s.shading);
}
int look_index(const RenderSettings& s) {
  const char* name = look_name(s);
  for (int i = 0; i < kLookCount; ++i)
    if (std::strcmp(name, kLookNames[i]) == 0) return i;
  return kLookCount - 1;  // points: the next press starts the cycle over
}

std::string model_label(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  const std::size_t dot = name.rfind('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

// The orbit camera: SCENES.md's camera turned about the origin by yaw (about +Y) and pitch, at
// `distance`. The orthographic view spans what the perspective one shows at the origin, so zoom
// works in both.
Camera orbit_camera(int width, int height, float pixel_aspect, Projection projection, float yaw_deg, float pitch_deg,
                    float distance) {
  constexpr float kFovY = 60.0f, kNear = 0.1f, kFar = 100.0f;
  Camera cam;
  const float aspect = static_cast<float>(width) / (static_cast<float>(height) * pixel_aspect);
  cam.set_orthographic(2.0f * distance * std::tan(glm::radians(kFovY * 0.5f)), aspect, kNear, kFar);
  cam.set_perspective(kFovY, aspect, kNear, kFar);
  cam.set_projection(projection);
  const float yaw = glm::radians(yaw_deg), pitch = glm::radians(pitch_deg);
  const glm::vec3 eye = distance * glm::vec3(std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw));
  cam.look_at(eye, glm::vec3(0.0f), glm::vec3(0.0f, 1.0f, 0.0f));
  return cam;
}

// Truecolor when the environment says so (research/terminal.md 6.1.7: COLORTERM, or a TERM that
// implies it, e.g. tmux's), else the xterm-256 palette.
ColorMode auto_color_mode(const TerminalEnv& env) {
  if (env.truecolor) return ColorMode::TrueColor;
  const char* term = std::getenv("TERM");
  const std::string t = term ? term : "";
  for (const char* hint : {"direct", "truecolor", "24bit", "tmux", "kitty"})
    if (t.find(hint) != std::string::npos) return ColorMode::TrueColor;
  return ColorMode::Palette256;
}

// The frame number a variable names, -1 for none, or for what is no whole number ("abc" had been
// frame 0).
long long frame_from_env(const char* name) {
  const char* v = std::getenv(name);
  if (!v || !*v) return -1;
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(v, &end, 10);
  return *end == '\0' && errno == 0 && n >= 0 ? n : -1;
}

// For the terminal-restore tests: TILERAST_TEST_THROW_AT_FRAME=N throws from the frame loop at
// frame N, TILERAST_TEST_ABORT_AT_FRAME=N aborts there as a failed debug assertion would.
void test_failure_hook(long long frame) {
  static const long long throw_at = [] {
    return frame_from_env("TILERAST_TEST_THROW_AT_FRAME");
  }();
  static const long long abort_at = [] {
    return frame_from_env("TILERAST_TEST_ABORT_AT_FRAME");
  }();
  if (frame == throw_at) throw std::runtime_error("test failure injected at frame " + std::to_string(frame));
  if (frame == abort_at) {
    std::fprintf(stderr, "tilerast: assertion failed (injected at frame %lld)\n", frame);
    std::abort();
  }
}

// One of the two frames in flight: the render target and, with the HUD on, the presented image
// (a HUD row on top of the rendered pixels).
struct FrameSlot {
  Framebuffer fb;
  std::vector<uint32_t> composed;
  int hud_px = 0;

  ImageView view() const {
    if (hud_px == 0) return fb.view();
    return {composed.data(), fb.width(), fb.height() + hud_px, fb.width()};
  }
  void compose() {
    if (hud_px == 0) return;
    const int w = fb.width();
    std::fill(composed.begin(), composed.begin() + std::size_t(w) * hud_px, kHudBg);
    for (int y = 0; y < fb.height(); ++y)
      std::memcpy(composed.data() + std::size_t(y + hud_px) * w, fb.color_row(y), std::size_t(w) * sizeof(uint32_t));
  }
  void resize(int w, int h, int hud) {
    fb.resize(w, h);
    hud_px = hud;
    composed.assign(hud ? std::size_t(w) * (h + hud) : 0, kHudBg);
  }
};

struct PresentOutcome {
  PresentResult result = PresentResult::Sent;
  int err = 0;
  double ms = 0.0;
};

class Demo {
 public:
  explicit Demo(DemoOptions& o) : o_(o) {}
  ~Demo() {
    stop_presenting();
    if (owned_in_fd_ >= 0) ::close(owned_in_fd_);
  }
  int run();

 private:
  // run's steps: the options checked and everything loaded before the terminal is touched (false:
  // an error was printed), the frames until the end of the run, and the terminal given back.
  bool prepare();
  bool dump_path_usable() const;  // --dump-last-frame can be written (false: an error was printed)
  void frame_loop();
  int shut_down(const std::string& error, double loop_seconds);
  void handle_input();
  void handle_event(const InputEvent& e);
  void resize_frames();
  void render_frame(FrameSlot& slot);
  void draw_hud();
  void start_present(FrameSlot& slot, bool must_deliver);
  bool finish_present();  // waits for the frame being presented; false when output failed
  void present_loop();    // the presenting thread
  void present(const ImageView& view, bool must_deliver);
  void stop_presenting();
  bool quit_signalled() const { return term_ && term_->quit_requested(); }
  bool open_input();  // the terminal to read keys and answers from; false (and a message) when none
  void wait_until(Clock::time_point t);
  ImageView on_screen(const ImageView& view) const;
  std::optional<TerminalSize> update_screen_size();
  void hold_last_frame();
  void give_terminal_back();  // at the end: the answers still on their way read, the type-ahead kept
  // The status requests and their answers, counted for the flow control and for Ctrl-Z.
  void request_sent(Clock::time_point t) {
    flow_.sent(t);
    Terminal::note_status_request_sent();
    ++requests_unwritten_;
  }
  void request_withdrawn() {
    flow_.withdraw();
    Terminal::note_status_request_withdrawn();
    --requests_unwritten_;
  }
  // After each write of the presenter: the requests counted (request_sent) whose frames are now
  // written whole, all but the one ending a tail still queued (there is at most one), can be
  // answered; a stop waits only for those (Terminal::note_status_request_written).
  void requests_written() {
    const int queued = presenter_->has_pending() ? 1 : 0;
    for (; requests_unwritten_ > queued; --requests_unwritten_) Terminal::note_status_request_written();
  }
  void answer_read() {
    flow_.answered(Clock::now());
    Terminal::note_status_answer_read();
    // A stop waits for the answers on their way four round trips, 50 ms at least (a second at most).
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(4 * flow_.last_round_trip()).count();
    Terminal::note_answer_wait(static_cast<int>(std::clamp<long long>(wait, 50, 1000)));
  }
  void print_statistics(double seconds) const;

  DemoOptions& o_;
  bool tty_ = false, hud_ = true, fixed_size_ = false;
  int fixed_w_ = 0, fixed_h_ = 0;
  int in_fd_ = 0;         // stdin, or the terminal on stdout when stdin is not a terminal
  int owned_in_fd_ = -1;  // that terminal, opened here (open_input)
  // The terminal's size in pixels, to which a frame larger than it (--size) is clipped.
  std::optional<TerminalSize> screen_px_;
  Glyph glyph_ = Glyph::HalfBlock;
  std::unique_ptr<Terminal> term_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<ConsolePresenter> presenter_;
  SceneBuilder builder_;
  std::vector<std::string> models_;
  std::vector<int> thread_counts_;
  int model_ = 0;
  RenderSettings settings_;
  Projection projection_ = Projection::Perspective;
  float yaw_ = 0.0f, pitch_ = 0.0f, distance_ = kCanonicalDistance;
  int spin_deg_ = 0;
  bool paused_ = false, quit_ = false;
  int requests_unwritten_ = 0;  // counted status requests not yet known written (requests_written)
  bool keyed_ = false;  // a key came while waiting for the next frame (wait_until)
  bool changed_ = true;  // a key came since the last frame was rendered (paused: nothing else changes it)
  // Changes to the frames or the presenter wait until no frame is being presented.
  bool resize_ = false, invalidate_ = false;

  FrameSlot slots_[2];
  // The presenting thread, one for the run (a thread per frame cost about 57 us of creating and
  // joining here, and an allocation, every frame), and its hand-off: the frame to present and
  // whether it must be delivered, under the mutex.
  std::thread presenting_;
  std::mutex present_mutex_;
  std::condition_variable present_cv_;
  bool job_ready_ = false, job_done_ = true, stop_presenting_ = false;
  ImageView job_view_{};
  bool job_must_deliver_ = false;
  bool in_flight_ = false;
  PresentOutcome outcome_;
  FrameSlot* last_presented_ = nullptr;
  // Frames on their way to the terminal (present/terminal_flow.h): only on a terminal, which
  // answers the status request that ends each frame.
  TerminalFlow flow_;
  double waited_ms_ = 0.0;  // for the terminal to take frames
  bool output_failed_ = false;
  std::string output_error_;

  FrameStats frame_stats_;
  int64_t frames_ = 0;
  double render_ms_total_ = 0.0, present_ms_total_ = 0.0, last_render_ms_ = 0.0, last_present_ms_ = 0.0;
  int64_t last_bytes_ = 0;
  // fps over the last half second, for the HUD
  Clock::time_point fps_window_start_;
  int64_t fps_window_frames_ = 0;
  double hud_fps_ = 0.0;
};

// A frame larger than the terminal (--size) is shown clipped to it: its rows had wrapped, and
// every row after the first landed in the wrong place.
ImageView Demo::on_screen(const ImageView& view) const {
  if (!screen_px_) return view;
  ImageView v = view;
  v.width = std::min(v.width, screen_px_->cols);
  v.height = std::min(v.height, screen_px_->rows);
  return v;
}

// Keys and the terminal's answers come from standard input; when that is not a terminal (`< file`,
// a pipe) they come from the terminal the frames go to, opened by its name. (Read from a file or a
// pipe, the demo could not be quit with q, and the answers were echoed into the picture.)
bool Demo::open_input() {
  if (Terminal::is_terminal(0)) return true;
  const char* name = ::ttyname(kOutFd);
  const int fd = name ? ::open(name, O_RDWR | O_CLOEXEC | O_NOCTTY) : -1;
  if (fd >= 0 && Terminal::is_terminal(fd)) {
    in_fd_ = owned_in_fd_ = fd;
    return true;
  }
  if (fd >= 0) ::close(fd);
  std::fprintf(stderr, "tilerast: error: standard input is not a terminal, and the demo reads its keys there "
                       "(use --frames N with standard output not a terminal to run without keys)\n");
  return false;
}

// Sleeps until t, reading keys and the terminal's answers as they come: an answer read only when the
// loop next woke would have made the round trip look as long as the frame period (--fps 10: 95 ms).
// A key ends the wait, so that it shows at once: at --fps 1, q had taken up to 0.95 s to quit.
void Demo::wait_until(Clock::time_point t) {
  keyed_ = false;
  while (term_ && !quit_ && !quit_signalled() && !keyed_) {
    const auto left = t - Clock::now();
    if (left <= Clock::duration::zero()) return;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
    const timespec timeout{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
    pollfd pfd{in_fd_, POLLIN, 0};
    const int ready = ::ppoll(&pfd, 1, &timeout, nullptr);
    if (ready > 0 && !(pfd.revents & POLLIN)) break;  // hung up: sleep the rest
    if (ready > 0) handle_input();
  }
  if (!term_ || (!quit_ && !quit_signalled() && !keyed_)) std::this_thread::sleep_until(t);
}

void Demo::handle_event(const InputEvent& e) {
  auto cycle_backend = [&] {
    const std::vector<Backend> all = supported_backends();
    auto it = std::find(all.begin(), all.end(), renderer_->backend());
    renderer_->set_backend(it == all.end() || it + 1 == all.end() ? all.front() : *(it + 1));
  };
  auto cycle_threads = [&] {
    auto it = std::upper_bound(thread_counts_.begin(), thread_counts_.end(), renderer_->threads());
    try {
      renderer_->set_threads(it == thread_counts_.end() ? thread_counts_.front() : *it);
    } catch (const std::runtime_error&) {  // the system would not start that many: back to the first
      renderer_->set_threads(thread_counts_.front());
    }
  };
  switch (e.key) {
    case Key::Left: yaw_ -= kKeyStepDeg; break;
    case Key::Right: yaw_ += kKeyStepDeg; break;
    case Key::Up: pitch_ += kKeyStepDeg; break;
    case Key::Down: pitch_ -= kKeyStepDeg; break;
    case Key::WheelUp: distance_ /= kZoomStep; break;
    case Key::WheelDown: distance_ *= kZoomStep; break;
    case Key::Drag:
      yaw_ -= kDragStepDeg * e.dx;
      pitch_ += kDragStepDeg * e.dy;
      break;
    case Key::Escape: quit_ = true; break;
    case Key::StatusReport: answer_read(); break;
    case Key::Ctrl:
      if (e.ch == 'l') invalidate_ = true;
      break;
    case Key::Char:
      switch (e.ch) {
        case 'a': case 'A': yaw_ -= kKeyStepDeg; break;
        case 'd': case 'D': yaw_ += kKeyStepDeg; break;
        case 'w': case 'W': pitch_ += kKeyStepDeg; break;
        case 's': case 'S': pitch_ -= kKeyStepDeg; break;
        case '+': case '=': distance_ /= kZoomStep; break;
        case '-': case '_': distance_ *= kZoomStep; break;
        case 'n': model_ = (model_ + 1) % int(models_.size()); break;
        case 'p': model_ = (model_ + int(models_.size()) - 1) % int(models_.size()); break;
        case 'm': apply_look((look_index(settings_) + 1) % kLookCount, settings_); break;
        case 'o':
          projection_ = projection_ == Projection::Perspective ? Projection::Orthographic : Projection::Perspective;
          break;
        case 'b': cycle_backend(); break;
        case 't': cycle_threads(); break;
        case 'h':
          hud_ = !hud_;
          resize_ = true;
          break;
        case ' ': paused_ = !paused_; break;
        case 'q': case 'Q': quit_ = true; break;
        default: break;
      }
      break;
  }
  pitch_ = std::clamp(pitch_, -89.0f, 89.0f);
  distance_ = std::clamp(distance_, kMinDistance, kMaxDistance);
  if (e.key != Key::StatusReport) keyed_ = changed_ = true;
}

void Demo::handle_input() {
  if (!term_) return;
  for (const InputEvent& e : term_->poll_input()) handle_event(e);
  if (term_->needs_repaint()) {  // (after SIGCONT: the stop read the answers on their way)
    invalidate_ = true;
    flow_.forget_unanswered();
    resize_ = true;  // a SIGWINCH while stopped went to the shell
  }
  if (term_->resized()) resize_ = true;
}

// The terminal's size now (in cells), and screen_px_ from it.
std::optional<TerminalSize> Demo::update_screen_size() {
  const int px_per_row = glyph_ == Glyph::HalfBlock ? 2 : 1;
  const std::optional<TerminalSize> ts = term_ ? term_->size() : Terminal::size_of(kOutFd);
  screen_px_.reset();
  if (ts && tty_) screen_px_ = TerminalSize{ts->cols, ts->rows * px_per_row};
  return ts;
}

// Frame sizes from --size or the terminal: the image fills the screen, less a HUD row.
// Only called while no frame is being presented.
void Demo::resize_frames() {
  const int px_per_row = glyph_ == Glyph::HalfBlock ? 2 : 1;
  int hud_px = hud_ ? px_per_row : 0;
  int w = fixed_w_, h = fixed_h_;
  const std::optional<TerminalSize> ts = update_screen_size();
  if (!fixed_size_) {
    const TerminalSize cells = ts.value_or(TerminalSize{kFallbackCols, kFallbackRows});
    // A terminal wider or taller than a frame can be (9000 columns) gets the largest frame, shown
    // clipped to it (it had ended the demo with the frame size's error).
    w = std::min(cells.cols, kMaxFrameSide);
    // A terminal of one row has no room for the HUD: the image gets the row.
    if (cells.rows < 2) hud_px = 0;
    h = std::clamp(cells.rows * px_per_row - hud_px, 1, kMaxFrameSide);
  }
  for (FrameSlot& s : slots_) s.resize(w, h, hud_px);
  last_presented_ = nullptr;
  presenter_->invalidate();
}

void Demo::render_frame(FrameSlot& slot) {
  const std::string& path = models_[std::size_t(model_)];
  const int w = slot.fb.width(), h = slot.fb.height();
  Scene scene = builder_.build_model(path, spin_deg_, w, h, projection_);
  const float pixel_aspect = glyph_ == Glyph::HalfBlock ? 1.0f : 2.0f;  // a space cell is twice as tall as wide
  scene.camera = orbit_camera(w, h, pixel_aspect, projection_, yaw_, pitch_, distance_);
  const auto t0 = Clock::now();
  renderer_->render(scene, settings_, slot.fb, &frame_stats_);
  slot.compose();
  last_render_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  render_ms_total_ += last_render_ms_;
}

void Demo::draw_hud() {
  if (!hud_ || slots_[0].hud_px == 0) return;  // no HUD row (a one-row terminal)
  const FrameStats& s = frame_stats_;
  const int w = slots_[0].fb.width(), h = slots_[0].fb.height();
  char line[512];
  // Most telling first, since a narrow terminal clips the end (where "paused" had been lost).
  std::snprintf(line, sizeof line,
                " %s%s | %.0f fps | %.2f ms render, %.2f ms present | %s %s | %s x%d tile %d | %.1f KB/frame | "
                "triangles: %llu drawn, %llu culled, %llu clipped",
                model_label(models_[std::size_t(model_)]).c_str(), paused_ ? " | paused" : "", hud_fps_, last_render_ms_, last_present_ms_,
                look_name(settings_), projection_ == Projection::Perspective ? "persp" : "ortho",
                backend_name(renderer_->backend()), renderer_->threads(), renderer_->tile_size_for(w, h),
                double(last_bytes_) / 1024.0, (unsigned long long)s.drawn,
                (unsigned long long)(s.culled_instance + s.culled_backface + s.culled_outside),
                (unsigned long long)s.clipped);
  presenter_->draw_text(0, 0, line, kHudFg, kHudBg);
}

// Presents the slot on the presenting thread while the caller renders the next frame.
void Demo::start_present(FrameSlot& slot, bool must_deliver) {
  in_flight_ = true;
  last_presented_ = &slot;
  if (!presenting_.joinable()) {
    try {
      presenting_ = std::thread([this] { present_loop(); });
    } catch (const std::system_error& e) {
      throw std::runtime_error(std::string("cannot start the presenting thread: ") + e.code().message());
    }
  }
  {
    const std::lock_guard<std::mutex> lock(present_mutex_);
    job_view_ = on_screen(slot.view());
    job_must_deliver_ = must_deliver;
    job_ready_ = true;
    job_done_ = false;
  }
  present_cv_.notify_all();
}

void Demo::present_loop() {
  std::unique_lock<std::mutex> lock(present_mutex_);
  for (;;) {
    present_cv_.wait(lock, [this] { return job_ready_ || stop_presenting_; });
    if (!job_ready_) return;
    job_ready_ = false;
    const ImageView view = job_view_;
    const bool must_deliver = job_must_deliver_;
    lock.unlock();
    present(view, must_deliver);
    lock.lock();
    job_done_ = true;
    present_cv_.notify_all();
  }
}

// A frame that must be delivered (the last one) is retried while the terminal is too busy to take it.
void Demo::present(const ImageView& view, bool must_deliver) {
  const auto t0 = Clock::now();
  // The status request that ends the frame is counted before the write (TerminalFlow::sent), and
  // taken back if the frame did not go: only a frame written or queued, not empty, ends with one.
  const bool requests = presenter_->options().status_requests;
  if (requests) request_sent(t0);
  PresentResult r = presenter_->present(view, kOutFd);
  while (must_deliver && r == PresentResult::Dropped && !quit_signalled()) {
    pollfd pfd{kOutFd, POLLOUT, 0};
    ::poll(&pfd, 1, 100);
    r = presenter_->present(view, kOutFd);
  }
  if (requests && !((r == PresentResult::Sent || r == PresentResult::Pending) && presenter_->last_stats().bytes_emitted > 0)) {
    request_withdrawn();
  }
  if (requests) requests_written();
  while (must_deliver && r == PresentResult::Pending && !quit_signalled() && !presenter_->flush(kOutFd, 100)) {
  }
  if (requests) requests_written();
  outcome_ = {r, presenter_->last_errno(), std::chrono::duration<double, std::milli>(Clock::now() - t0).count()};
}

// Waits for the frame in flight, then ends the presenting thread.
void Demo::stop_presenting() {
  if (!presenting_.joinable()) return;
  {
    std::unique_lock<std::mutex> lock(present_mutex_);
    present_cv_.wait(lock, [this] { return job_done_; });
    stop_presenting_ = true;
  }
  present_cv_.notify_all();
  presenting_.join();
}

bool Demo::finish_present() {
  {
    std::unique_lock<std::mutex> lock(present_mutex_);
    present_cv_.wait(lock, [this] { return job_done_; });
  }
  if (!in_flight_) return !output_failed_;
  in_flight_ = false;
  last_present_ms_ = outcome_.ms;
  present_ms_total_ += outcome_.ms;
  if (outcome_.result == PresentResult::Dropped) last_presented_ = nullptr;
  if (outcome_.result != PresentResult::Dropped) last_bytes_ = presenter_->last_stats().bytes_emitted;
  if (outcome_.result == PresentResult::Error) {
    last_presented_ = nullptr;
    output_failed_ = true;
    // A reader that went away (`| head -c 100`) ends the demo cleanly.
    if (outcome_.err != EPIPE) output_error_ = std::string("writing to standard output: ") + std::strerror(outcome_.err);
    return false;
  }
  return true;
}

void Demo::hold_last_frame() {
  while (!quit_ && !quit_signalled()) {
    pollfd pfd{in_fd_, POLLIN, 0};
    if (::poll(&pfd, 1, 200) > 0 && (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) && !(pfd.revents & POLLIN)) break;
    if (!term_) break;
    for (const InputEvent& e : term_->poll_input()) {
      if (e.key == Key::StatusReport) answer_read();
      if (e.key == Key::Ctrl && e.ch == 'l') invalidate_ = true;
      if (e.key == Key::Escape || (e.key == Key::Char && (e.ch == 'q' || e.ch == 'Q'))) quit_ = true;
    }
    // A resize (or a stop and continue, or Ctrl-L) redraws the held frame, clipped to the new size:
    // the terminal had been left with what it kept of the old screen.
    const bool continued = term_->needs_repaint();
    if (continued) flow_.forget_unanswered();
    if ((term_->resized() || continued || invalidate_) && last_presented_ && !quit_) {
      invalidate_ = false;
      update_screen_size();
      presenter_->invalidate();
      draw_hud();
      start_present(*last_presented_, true);
      if (!finish_present()) break;
    }
  }
}

// Gives the terminal back (Terminal::give_back): answers that arrived after it would be typed into
// the shell (as "^[[0n"), so those still on their way are read first, up to the flow's stall limit
// (also after SIGINT or SIGTERM: Ctrl-C is a usual way to quit; after SIGHUP the terminal is gone
// and the read says so). What is typed after the end is left for the shell. A terminal that has not
// answered yet (the demo quit within its first frames, or it never answers) is given 200 ms.
void Demo::give_terminal_back() {
  if (!term_) return;
  // (On a slow link the answers take as long as its round trips: the flow's stall limit, a second
  // or four round trips, up to 8 s. Waiting a second had left them typed into the shell.)
  const auto wait = flow_.answering() ? flow_.stall_limit() : std::chrono::milliseconds(200);
  term_->give_back(std::chrono::duration_cast<std::chrono::milliseconds>(wait));
}

void Demo::print_statistics(double seconds) const {
  const PresentTotals& t = presenter_->totals();
  const double n = frames_ > 0 ? double(frames_) : 1.0;
  const double sent = t.frames > 0 ? double(t.frames) : 1.0;
  std::fprintf(stderr,
               "demo: %s in %.2f s, %.1f fps (%lld shown, %.1f fps), render %.3f ms/frame, present %.3f ms/frame, "
               "%.0f bytes/frame, %.0f cells changed/frame, %lld dropped\n",
               count_of(frames_, "frame").c_str(), seconds, seconds > 0 ? double(frames_) / seconds : 0.0, (long long)t.frames,
               seconds > 0 ? double(t.frames) / seconds : 0.0, render_ms_total_ / n,
               present_ms_total_ / n, double(t.bytes_emitted) / sent, double(t.cells_changed) / sent,
               (long long)t.frames_dropped);
  if (flow_.answering()) {
    std::fprintf(stderr, "demo: terminal round trip %.2f ms at the least; %.2f s waiting for it to take frames\n",
                 std::chrono::duration<double, std::milli>(flow_.min_round_trip()).count(), waited_ms_ / 1000.0);
  }
}

int Demo::run() {
  if (!prepare()) return 1;
  if (tty_) {
    if (!open_input()) return 1;
    Terminal::Options to;
    to.in_fd = in_fd_;
    to.mouse = true;
    to.graceful_quit = true;
    term_ = std::make_unique<Terminal>(to);
  } else {
    std::signal(SIGPIPE, SIG_IGN);  // a vanished reader is EPIPE from write()
  }
  std::string error;
  const auto start = Clock::now();
  double loop_seconds = 0.0;
  try {
    frame_loop();
    // (The time taken once the last frame is presented: its present time is in the statistics.)
    const bool presented = finish_present();
    loop_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const bool delivered = presented && !quit_signalled() && frames_ == o_.frames;
    if (!o_.dump_last_frame.empty()) {
      // Only the slot of a frame that was encoded holds what the terminal shows.
      if (last_presented_) write_png(o_.dump_last_frame, last_presented_->fb.view());
      else if (output_error_.empty() && frames_ > 0) error = "the last frame was not shown; " + o_.dump_last_frame + " not written";
    }
    if (o_.hold && delivered) hold_last_frame();
  } catch (const std::exception& e) {
    error = error_text(e);
  }
  return shut_down(error, loop_seconds);
}

bool Demo::prepare() {
  tty_ = Terminal::is_terminal(kOutFd);
  if (!tty_ && o_.frames == 0) {
    std::fprintf(stderr, "tilerast: error: standard output is not a terminal (use --frames N to run anyway, or tilerast render for PNG output)\n");
    return false;
  }
  ConsolePresenter::Options po;
  const TerminalEnv env = detect_terminal_env();
  if (o_.color == "auto") {
    if (env.no_color || env.dumb) {
      std::fprintf(stderr, "tilerast: error: %s, and the demo cannot show an image without colour (pass --color truecolor or --color 256 to override)\n",
                   env.no_color ? "NO_COLOR is set" : "TERM is unset or dumb");
      return false;
    }
    po.color = auto_color_mode(env);
  } else {
    po.color = o_.color == "256" ? ColorMode::Palette256 : ColorMode::TrueColor;
  }
  if (!o_.dump_last_frame.empty() && !dump_path_usable()) return false;
  if (o_.glyph == "auto") {
    const LocaleCharset charset = detect_locale_charset();
    glyph_ = charset.utf8 ? Glyph::HalfBlock : Glyph::Space;
    if (!charset.utf8) {
      const std::string which = charset.value.empty() ? "none of LC_ALL, LC_CTYPE and LANG is set" : charset.variable + "=" + charset.value;
      std::fprintf(stderr, "tilerast: warning: the locale is not UTF-8 (%s): spaces, one pixel a cell (--glyph halfblock for half blocks)\n",
                   which.c_str());
    }
  } else {
    glyph_ = o_.glyph == "space" ? Glyph::Space : Glyph::HalfBlock;
  }
  po.glyph = glyph_;
  hud_ = o_.hud == "on";
  distance_ = static_cast<float>(o_.distance);
  if (!o_.size.empty()) {
    parse_size(o_.size, fixed_w_, fixed_h_);
    fixed_size_ = true;
  }

  // Paths on the command line are relative to the working directory; a name that is no file there
  // is tried in the assets directory (SceneBuilder::model_file). The default models are the
  // assets directory's, by their full paths (as names, a cow.obj in the working directory had been
  // shown instead of the bundled one, and a missing asset's error had named the working directory).
  models_ = o_.models;
  if (models_.empty())
    for (const char* name : kDefaultModels) models_.push_back(builder_.asset_dir() + "/" + name);
  // Every model loads before the screen is taken: a bad one is a one-line error here (switching to
  // it with n had ended the demo mid-run), and each one's warnings are printed (only the first
  // model's had been). The five assets take about 0.1 s.
  for (const std::string& m : models_) builder_.model_file(m);
  for (const std::string& w : builder_.warnings()) std::fprintf(stderr, "tilerast: warning: %s\n", w.c_str());
  settings_ = o_.common.settings(ShadingMode::Phong);
  projection_ = o_.common.projection_kind();
  renderer_ = std::make_unique<Renderer>(o_.common.renderer_config());
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  // t cycles 1, 2, 4, ... up to the cores, and through a --threads count outside that list too.
  for (int t = 1; t < cores; t *= 2) thread_counts_.push_back(t);
  thread_counts_.push_back(cores);
  if (!std::binary_search(thread_counts_.begin(), thread_counts_.end(), renderer_->threads())) {
    thread_counts_.insert(std::upper_bound(thread_counts_.begin(), thread_counts_.end(), renderer_->threads()),
                          renderer_->threads());
  }
  po.status_requests = tty_;  // a pipe does not answer
  presenter_ = std::make_unique<ConsolePresenter>(po);
  return true;
}

// Found out before the run rather than after it: standard output carries the frames, and a
// directory that is not there fails only when the frame is written.
bool Demo::dump_path_usable() const {
  const std::string& path = o_.dump_last_frame;
  if (writes_to_stdout(path)) {
    std::fprintf(stderr, "tilerast: error: --dump-last-frame %s: standard output carries the frames; give a file\n", path.c_str());
    return false;
  }
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty() && !std::filesystem::is_directory(dir, ec)) {
    std::fprintf(stderr, "tilerast: error: --dump-last-frame %s: no directory %s\n", path.c_str(), dir.string().c_str());
    return false;
  }
  // A directory, or a file that can be neither written nor replaced (/proc/version).
  // (With the system's reason: a read-only file system and a directory not ours read alike.)
  std::string why;
  if (std::filesystem::is_directory(path, ec)) why = "is a directory";
  else if (::access(path.c_str(), F_OK) == 0 && ::access(path.c_str(), W_OK) != 0) why = std::string("cannot be written (") + std::strerror(errno) + ")";
  else if (::access(dir.empty() ? "." : dir.c_str(), W_OK) != 0 && ::access(path.c_str(), F_OK) != 0) why = std::string("cannot be created there (") + std::strerror(errno) + ")";
  if (!why.empty()) {
    std::fprintf(stderr, "tilerast: error: --dump-last-frame %s %s\n", path.c_str(), why.c_str());
    return false;
  }
  return true;
}

// Frames until q, a signal, --frames N or an output error; each rendered while the one before is
// presented.
void Demo::frame_loop() {
  resize_frames();
  const auto period = o_.fps > 0 ? std::chrono::nanoseconds(1'000'000'000LL / o_.fps) : std::chrono::nanoseconds(0);
  auto deadline = Clock::now();
  fps_window_start_ = Clock::now();
  int cur = 0;
  while (!quit_ && !quit_signalled() && (o_.frames == 0 || frames_ < o_.frames)) {
    handle_input();
    if (quit_ || quit_signalled()) break;
    if (resize_ || invalidate_) {
      if (!finish_present()) break;
      if (resize_) resize_frames();
      if (invalidate_) presenter_->invalidate();
      resize_ = invalidate_ = false;
      changed_ = true;  // (a new size, or a screen to paint again, is drawn paused too)
    }
    // While the terminal has not yet read the frames on their way, render nothing: waiting for
    // its answers (which wake the poll) keeps what is queued, and so the delay before a key shows,
    // to a frame or two. The last frame of --frames N goes regardless.
    const bool last_one = o_.frames > 0 && frames_ + 1 == o_.frames;
    if (!last_one && !flow_.may_send(Clock::now(), period)) {
      const auto w0 = Clock::now();
      pollfd pfd{in_fd_, POLLIN, 0};
      ::poll(&pfd, 1, 5);
      waited_ms_ += std::chrono::duration<double, std::milli>(Clock::now() - w0).count();
      continue;
    }
    // Paused, with no key since the last frame, the picture is the same: nothing is rendered or
    // sent until a key (the HUD's timings had been sent again 60 times a second, each with a
    // status request). --frames N does not count the frames not rendered.
    if (paused_ && !changed_ && !last_one) {
      wait_until(Clock::now() + std::chrono::milliseconds(250));
      continue;
    }
    changed_ = false;
    // The slot was presented two frames ago; that frame was finished before the last start.
    render_frame(slots_[cur]);
    test_failure_hook(frames_);
    if (!finish_present()) break;
    draw_hud();
    start_present(slots_[cur], last_one);
    ++frames_;
    ++fps_window_frames_;
    if (!paused_) spin_deg_ = (spin_deg_ + 1) % 360;
    cur ^= 1;

    const auto now = Clock::now();
    const double window_s = std::chrono::duration<double>(now - fps_window_start_).count();
    if (window_s >= 0.5) {
      hud_fps_ = double(fps_window_frames_) / window_s;
      fps_window_start_ = now;
      fps_window_frames_ = 0;
    }
    if (period.count() > 0) {
      deadline += period;
      // After a stall, start over from now instead of rushing to catch up.
      if (deadline < now - period) deadline = now;
      wait_until(deadline);
    }
  }
}

// The frame in flight finished, the answers still on their way read, the terminal given back, and
// the run's status: 1 after an error, 128 + n after signal n, else 0.
int Demo::shut_down(const std::string& error, double loop_seconds) {
  int status = 0;
  stop_presenting();  // (on either path: waits for the frame in flight before the terminal is restored)
  // The tail of a frame still queued (its write would have blocked) ends with a status request:
  // it goes now, 200 ms at most, or its answer is not waited for.
  if (term_ && presenter_->has_pending() && !presenter_->flush(kOutFd, 200)) request_withdrawn();
  if (term_) requests_written();
  give_terminal_back();
  const int signalled = quit_signalled() ? term_->quit_signal() : 0;  // (one that came meanwhile too)
  if (!error.empty() || !output_error_.empty()) {
    std::fprintf(stderr, "tilerast: error: %s\n", error.empty() ? output_error_.c_str() : error.c_str());
    status = 1;
  }
  if (status == 0 && (o_.frames > 0 || o_.common.verbose)) print_statistics(loop_seconds);  // (an error is one line)
  if (signalled && status == 0) {
    // As a shell reports a process the signal ended: 128 + its number (130 for Ctrl-C).
    std::fprintf(stderr, "tilerast: stopped by a signal (%s)\n", strsignal(signalled));
    status = 128 + signalled;
  }
  return status;
}

}  // namespace

Command add_demo_command(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Show models turning in the terminal (keys: arrows/WASD orbit, +/- zoom, "
                                             "n/p model, m shading and wireframe, o projection, b backend, t threads, "
                                             "h HUD, space pause, Ctrl-L redraw, q or Esc quit; mouse: drag orbits, "
                                             "wheel zooms)");
  cmd->add_option("models", o->models, "OBJ files to show (default: the five models of the assets directory: spot/spot.obj, cow.obj, stanford-bunny.obj, suzanne.obj, teapot.obj)");
  cmd->add_option("--fps", o->fps, "Frame rate cap (default 60; 0 = as fast as the terminal takes frames)")->transform(whole_number_in(0, 1000));
  CLI::Option* frames =
      cmd->add_option("--frames", o->frames, "Quit after N frames and print statistics to stderr")->transform(whole_number_in(1, 100000000));
  cmd->add_option("--hud", o->hud, "Status line on the top row: on or off")->check(CLI::IsMember({"on", "off"}));
  cmd->add_option("--dump-last-frame", o->dump_last_frame, "Write the rendered pixels of the last presented frame (without the HUD row) to this PNG")
      ->check(kNotEmpty);
  // (Without --frames the run ends only by q or a signal, which would end the hold too.)
  cmd->add_flag("--hold", o->hold, "With --frames N: keep the last frame on screen until q, Esc or a signal")->needs(frames);
  cmd->add_option("--color", o->color, "truecolor, 256 or auto (from COLORTERM and TERM)")
      ->check(CLI::IsMember({"truecolor", "256", "auto"}));
  cmd->add_option("--glyph", o->glyph, "halfblock (2 pixels per cell), space (1 pixel per cell) or auto (halfblock if the locale is UTF-8)")
      ->check(CLI::IsMember({"halfblock", "space", "auto"}));
  cmd->add_option("--size", o->size, "Fixed frame size WxH in pixels instead of following the terminal (shown clipped to it)")
      ->check(kNotEmpty);
  cmd->add_option("--distance", o->distance, "The camera's distance at the start (default 2.5; + and - zoom from there)")
      ->transform(decimal_in(0.6, 20.0));  // (kMinDistance and kMaxDistance as written: 0.6f is above 0.6)
  o->common.add_to(*cmd);
  // (The demo's statistics are the run's: no stage times, which change frame to frame.)
  cmd->get_option("--verbose")->description("Print the run's statistics at the end, as --frames N does");
  return [o] { return Demo(*o).run(); };
}

}  // namespace tr::cli
