#include "scene/canonical_scenes.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "scene/procedural.h"

namespace tr {

const std::vector<SceneSpec>& canonical_scenes() {
  static const std::vector<SceneSpec> scenes = {
      {"bunny-1080p", "stanford-bunny.obj", 1920, 1080, ShadingMode::Phong},
      {"spot-1080p", "spot/spot.obj", 1920, 1080, ShadingMode::Phong},
      {"spot-console", "spot/spot.obj", 240, 134, ShadingMode::Phong},
      {"sphere-1m", "procedural:sphere", 1920, 1080, ShadingMode::Phong},
      {"quads-64", "procedural:quads64", 1920, 1080, ShadingMode::Unlit},
  };
  return scenes;
}

const SceneSpec* find_scene(std::string_view name) {
  for (const SceneSpec& s : canonical_scenes()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::string canonical_scene_list() {
  std::string out;
  for (const SceneSpec& s : canonical_scenes()) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

Camera canonical_camera(int width, int height, Projection projection, float distance) {
  constexpr float kFovY = 60.0f, kNear = 0.1f, kFar = 100.0f;
  Camera cam;
  cam.look_at({0.0f, 0.0f, distance}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
  const float aspect = static_cast<float>(width) / static_cast<float>(height);
  // The orthographic view covers what the perspective one shows in the plane through the origin.
  cam.set_orthographic(2.0f * distance * std::tan(glm::radians(kFovY * 0.5f)), aspect, kNear, kFar);
  cam.set_perspective(kFovY, aspect, kNear, kFar);
  cam.set_projection(projection);
  return cam;
}

const std::string& default_asset_dir() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    const char* env = std::getenv("TILERAST_ASSETS");
    std::error_code ec;
    if (env && *env) {  // made absolute, so that every message names the same path
      fs::path absolute = fs::absolute(env, ec).lexically_normal();
      if (!absolute.has_filename() && absolute != absolute.root_path()) absolute = absolute.parent_path();  // "dir/"
      return ec ? std::string(env) : absolute.string();
    }
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path installed = exe.parent_path().parent_path() / "share" / "tilerast" / "assets";
      if (fs::is_directory(installed, ec)) return installed.string();
    }
    return std::string(TILERAST_ASSET_DIR);
  }();
  return dir;
}

SceneBuilder::SceneBuilder(std::string asset_dir) : asset_dir_(std::move(asset_dir)) {}

const Model& SceneBuilder::model(const std::string& key) {
  auto it = models_.find(key);
  if (it != models_.end()) return *it->second;
  auto m = std::make_unique<Model>();
  if (key == "procedural:sphere") {
    *m = make_uv_sphere();
  } else if (key == "procedural:quads64") {
    *m = make_quads64();
  } else {
    const bool absolute = !key.empty() && key[0] == '/';
    const std::string path = absolute || key.rfind("./", 0) == 0 ? key : asset_dir_ + "/" + key;
    LoadWarnings w;
    *m = load_obj(path, &w);
    for (std::string& line : w.messages) warnings_.push_back(std::move(line));
  }
  if (key != "procedural:quads64") normalize_placement(*m);
  return *models_.emplace(key, std::move(m)).first->second;
}

Scene SceneBuilder::orbit_scene(const Model& m, int frame, int width, int height, Projection projection,
                                float distance) {
  Scene scene;
  scene.camera = canonical_camera(width, height, projection, distance);
  scene.lights = canonical_lights();
  ModelInstance inst;
  inst.model = &m;
  // Frame k turns k mod 360 degrees, reduced here in integers: as a float, frame 33554530 (10
  // degrees) had been 33554528 (8). (Transform::matrix also reduces, a negative k too.)
  inst.transform.rotation_deg = {0.0f, static_cast<float>(frame % 360), 0.0f};
  scene.instances.push_back(inst);
  return scene;
}

Scene SceneBuilder::build(const SceneSpec& spec, int frame, Projection projection, float distance) {
  const Model& m = model(spec.mesh);
  if (spec.fixed_view()) {
    // SCENES.md: no placement or rotation; the camera at the origin looking down -Z.
    Scene scene;
    scene.camera = canonical_camera(spec.width, spec.height, projection);
    scene.camera.look_at({0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f});
    scene.lights = canonical_lights();
    ModelInstance inst;
    inst.model = &m;
    scene.instances.push_back(inst);
    return scene;
  }
  return orbit_scene(m, frame, spec.width, spec.height, projection, distance);
}

const Model& SceneBuilder::model_file(const std::string& path) {
  auto it = file_keys_.find(path);  // (the demo asks every frame: resolved once)
  if (it == file_keys_.end()) {
    namespace fs = std::filesystem;
    std::error_code ec;
    std::string key = path;  // an asset's name when no file is there but one is in the assets
    if (path.empty() || path[0] == '/' || fs::exists(path, ec) || !fs::exists(asset_dir_ + "/" + path, ec)) {
      // As given, made absolute so that model() does not take it for an asset name (and a missing
      // file's error names the path the user can look for).
      const fs::path absolute = fs::absolute(path, ec);
      if (!ec && !path.empty()) key = absolute.lexically_normal().string();
    }
    it = file_keys_.emplace(path, std::move(key)).first;
  }
  try {
    return model(it->second);
  } catch (const std::runtime_error& e) {
    // A relative name found in neither place: the error names the assets directory too (it had
    // named only the working directory's file, whatever TILERAST_ASSETS said).
    namespace fs = std::filesystem;
    std::error_code ec;
    const bool relative = !path.empty() && path[0] != '/';
    if (relative && !fs::exists(path, ec) && !fs::exists(asset_dir_ + "/" + path, ec))
      throw std::runtime_error(std::string(e.what()) + " (nor in the assets directory, " + asset_dir_ + ")");
    throw;
  }
}

Scene SceneBuilder::build_model(const std::string& path, int frame, int width, int height, Projection projection,
                                float distance) {
  return orbit_scene(model_file(path), frame, width, height, projection, distance);
}

}  // namespace tr
