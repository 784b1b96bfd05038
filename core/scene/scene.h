#pragma once
// What one frame draws: instances seen by a camera under some lights.
#include <cstdint>
#include <vector>

#include "../pipeline/framebuffer.h"
#include "camera.h"
#include "lights.h"
#include "model.h"

namespace tr {

// The instances' models are borrowed (ModelInstance::model): they must outlive the frames that draw
// them. A default Scene has the ambient light alone (0.2): canonical_lights() (lights.h) adds
// SCENES.md's directional one.
struct Scene {
  std::vector<ModelInstance> instances;  // drawn in this order
  Camera camera;                         // its aspect ratio is the caller's (the framebuffer's w / h)
  Lights lights;
  uint32_t clear_color = pack_rgba(25, 25, 25);
};

}  // namespace tr
