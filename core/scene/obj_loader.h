#pragma once
// OBJ + MTL loading through tinyobjloader.
#include <string>
#include <vector>

#include "model.h"

namespace tr {

struct LoadWarnings {
  std::vector<std::string> messages;  // one line each, e.g. a missing texture (rendering goes on)
};

// Loads a Wavefront OBJ: faces triangulated, positions, normals, UVs with their own per-corner
// indices, materials from the MTL (Kd colour, map_Kd texture relative to the MTL file).
// Missing normals are computed (area-weighted). Throws std::runtime_error("<path>: <reason>") for a
// missing/unreadable file, malformed content, out-of-range indices, non-finite coordinates, no
// faces, or sizes over the stated limits. Missing textures are warnings (the Kd colour is used).
Model load_obj(const std::string& path, LoadWarnings* warnings = nullptr);

}  // namespace tr
