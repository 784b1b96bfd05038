#include "pipeline/clip.h"

#include <algorithm>

#include "pipeline/fixed_point.h"

namespace tr {

GuardBand guard_band_for(int width, int height) {
  // Screen x = (ndc + 1) * W / 2 lies within [-G, W + G] when |ndc| <= 1 + 2G / W.
  return {1.0f + 2.0f * kGuardBandPixels / static_cast<float>(width),
          1.0f + 2.0f * kGuardBandPixels / static_cast<float>(height)};
}

namespace {

// The clipper works in doubles and rounds the polygon to floats once at the end. In floats, a vertex
// made by cutting an edge between two vertices far out (a ground plane 1e12 across) came out with
// an error of |coordinate| * 2^-24 (60,000 clip units at 1e12), far more than the guard band's
// margin: a triangle covering the whole view filled half of it. Doubles keep that error within a
// pixel for coordinates up to about 1e15 times w.
struct DVertex {
  glm::dvec4 pos;
  double var[kMaxVaryings];
  bool original;  // the edge from this vertex to the next is part of an edge of the triangle
  int source;     // the triangle's vertex this is (0, 1, 2), or -1 for a cut
};

// Signed distance to each clip plane; inside when >= 0.
double plane_distance(const glm::dvec4& p, uint32_t plane, const GuardBand& g) {
  switch (plane) {
    case kOutNear: return p.z + p.w;
    case kOutFar: return p.w - p.z;
    case kOutGuardLeft: return p.x + double(g.gx) * p.w;
    case kOutGuardRight: return double(g.gx) * p.w - p.x;
    case kOutGuardBottom: return p.y + double(g.gy) * p.w;
    case kOutGuardTop: return double(g.gy) * p.w - p.y;
    default: return 0.0;
  }
}

void lerp_vertex(const DVertex& in, const DVertex& out, double t, int n, DVertex& r) {
  r.pos = in.pos + (out.pos - in.pos) * t;
  for (int i = 0; i < n; ++i) r.var[i] = in.var[i] + (out.var[i] - in.var[i]) * t;
}

DVertex widened(const ClipVertex& v, const glm::dvec4* exact, int source, int n) {
  DVertex d;
  d.original = true;
  d.source = source;
  d.pos = exact ? *exact : glm::dvec4(v.pos);
  for (int i = 0; i < n; ++i) d.var[i] = v.var[i];
  return d;
}

}  // namespace

int clip_triangle(const ClipVertex& a, const ClipVertex& b, const ClipVertex& c, uint32_t planes,
                  const GuardBand& g, int varying_count, ClipVertex* out, bool* original_edges,
                  const glm::dvec4* exact) {
  const ClipVertex* const input[3] = {&a, &b, &c};
  DVertex buf[2][kMaxClipVertices];
  DVertex* src = buf[0];
  DVertex* dst = buf[1];
  for (int k = 0; k < 3; ++k) src[k] = widened(*input[k], exact ? exact + k : nullptr, k, varying_count);
  int n = 3;
  for (uint32_t bit = 1; bit <= kOutGuardTop && n > 0; bit <<= 1) {
    if (!(planes & bit & kOutClip)) continue;
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const DVertex& p = src[i];
      const DVertex& q = src[(i + 1) % n];
      const double dp = plane_distance(p.pos, bit, g), dq = plane_distance(q.pos, bit, g);
      const bool p_in = dp >= 0.0, q_in = dq >= 0.0;
      // A convex polygon gains at most one vertex a plane: 3 + 6 planes = kMaxClipVertices. One
      // made a hair concave by rounding (vertices within an ulp of the plane on either side) could
      // cross a plane four times; its extra vertices, all but on the plane, are dropped rather
      // than written past the buffers (here and the caller's).
      if (p_in && m < kMaxClipVertices) dst[m++] = p;
      if (p_in != q_in && m < kMaxClipVertices) {
        // Always from the inside vertex to the outside one: the same numbers for a shared edge.
        const DVertex& in = p_in ? p : q;
        const DVertex& ou = p_in ? q : p;
        const double din = p_in ? dp : dq, dout = p_in ? dq : dp;
        DVertex& cut = dst[m++];
        lerp_vertex(in, ou, din / (din - dout), varying_count, cut);
        // Leaving, the edge from the cut runs along the plane to where the polygon comes back in;
        // entering, it is the rest of p -> q.
        cut.original = !p_in && p.original;
        cut.source = -1;
      }
    }
    n = m;
    std::swap(src, dst);
  }
  for (int k = 0; k < n; ++k) {
    // A vertex of the triangle keeps its own position, bit for bit: the vertex stage's, which its
    // unclipped neighbours are snapped from (no crack along a shared edge).
    out[k].pos = src[k].source >= 0 ? input[src[k].source]->pos : glm::vec4(src[k].pos);
    if (original_edges) original_edges[k] = src[k].original;
    for (int i = 0; i < varying_count; ++i) out[k].var[i] = static_cast<float>(src[k].var[i]);
  }
  return n;
}

}  // namespace tr
