#pragma once
// The canonical scenes of SCENES.md, built frame by frame. Models are loaded once and kept.
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "../pipeline/draw_state.h"
#include "obj_loader.h"
#include "scene.h"

namespace tr {

struct SceneSpec {
  std::string name;
  std::string mesh;  // asset path relative to the asset directory, or "procedural:sphere" / "procedural:quads64"
  int width, height;
  ShadingMode shading;  // the scene's defined shading (Phong diffuse, or the quads' texel colour)

  // quads-64: its camera sits at the origin and its model does not turn, whatever the frame or
  // camera distance asked for.
  bool fixed_view() const { return mesh == "procedural:quads64"; }
};

const std::vector<SceneSpec>& canonical_scenes();
const SceneSpec* find_scene(std::string_view name);  // null when unknown
std::string canonical_scene_list();                  // "bunny-1080p, spot-1080p, ..."

// Where the models of the canonical scenes (and asset names given as --model) are: the directory in
// TILERAST_ASSETS when it is set; else, for an installed tilerast, <prefix>/share/tilerast/assets
// beside the running program's <prefix>/bin; else the checkout's assets/ (TILERAST_ASSET_DIR, fixed
// at build time). Worked out once.
const std::string& default_asset_dir();

// SCENES.md's camera distance: the eye at (0, 0, 2.5).
constexpr float kCanonicalDistance = 2.5f;

class SceneBuilder {
 public:
  explicit SceneBuilder(std::string asset_dir = default_asset_dir());

  // Frame k of a canonical scene: the model rotated k degrees about +Y, SCENES.md's camera and light.
  // `distance` moves the camera along +Z (nearer than 1 it is inside the placed model's bounding
  // sphere, and the near plane cuts it); quads-64's camera, at the origin, stays where it is.
  Scene build(const SceneSpec& spec, int frame, Projection projection = Projection::Perspective,
              float distance = kCanonicalDistance);
  // Any OBJ (a path as model_file() takes it) with the same placement, camera and light conventions.
  Scene build_model(const std::string& path, int frame, int width, int height,
                    Projection projection = Projection::Perspective, float distance = kCanonicalDistance);

  // Loads (once) a model by asset-relative name (or absolute path); normalized placement applied.
  const Model& model(const std::string& key);
  // The same for a path a user gave: relative to the working directory, and when no file is there,
  // to the assets directory (so `--model teapot.obj` finds the bundled teapot from anywhere).
  const Model& model_file(const std::string& path);
  const std::vector<std::string>& warnings() const { return warnings_; }
  const std::string& asset_dir() const { return asset_dir_; }

 private:
  Scene orbit_scene(const Model& m, int frame, int width, int height, Projection projection, float distance);

  std::string asset_dir_;
  std::map<std::string, std::unique_ptr<Model>> models_;
  std::map<std::string, std::string> file_keys_;  // model_file()'s paths, resolved
  std::vector<std::string> warnings_;
};

// SCENES.md's camera for a width x height frame: at (0, 0, 2.5) looking at the origin, 60 degrees
// vertical FOV, near 0.1, far 100; the orthographic variant spans the same height at the origin.
// Another distance moves the eye along +Z (the orthographic span with it).
Camera canonical_camera(int width, int height, Projection projection, float distance = kCanonicalDistance);

}  // namespace tr
