#pragma once
// The procedural meshes of SCENES.md: the `sphere-1m` UV sphere and the `quads-64` layers.
#include "model.h"

namespace tr {

// Radius-1 UV sphere: vertex (r, s) for r in 0..rings, s in 0..slices at theta = pi * r / rings,
// phi = 2 * pi * s / slices, position = normal = (sin(theta) cos(phi), cos(theta), -sin(theta) sin(phi)),
// UV = (s / slices, 1 - r / rings). Two counter-clockwise (seen from outside) triangles per cell,
// degenerate pole triangles included, so the defaults give sphere-1m's 1,048,576 triangles over
// (rings + 1) * (slices + 1) vertices (seam and pole vertices are not merged). Checker texture.
// Throws std::invalid_argument for slices < 3, rings < 2 or more than 50 million triangles.
Model make_uv_sphere(int slices = 1024, int rings = 512);

// quads-64: 64 quads (two triangles each, counter-clockwise seen from the origin looking down -Z),
// quad i at z = -(0.5 + i / 16), x in [-1.6, 1.6], y in [-0.9, 0.9], UV (0, 0) bottom left, normals
// +Z, stored back to front (quad 63 first). Checker texture. Not to be placement-normalized.
Model make_quads64();

}  // namespace tr
