#pragma once
// What one frame draws: instances seen by a camera under some lights.
#include <cstdint>
#include <vector>

#include "pipeline/framebuffer.h"
#include "scene/camera.h"
#include "scene/lights.h"
#include "scene/model.h"

namespace tr {

struct Scene {
  std::vector<ModelInstance> instances;  // drawn in this order
  Camera camera;
  Lights lights;
  uint32_t clear_color = pack_rgba(25, 25, 25);
};

}  // namespace tr
