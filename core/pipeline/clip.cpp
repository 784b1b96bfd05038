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

// Signed distance to each clip plane; inside when >= 0.
float plane_distance(const glm::vec4& p, uint32_t plane, const GuardBand& g) {
  switch (plane) {
    case kOutNear: return p.z + p.w;
    case kOutFar: return p.w - p.z;
    case kOutGuardLeft: return p.x + g.gx * p.w;
    case kOutGuardRight: return g.gx * p.w - p.x;
    case kOutGuardBottom: return p.y + g.gy * p.w;
    case kOutGuardTop: return g.gy * p.w - p.y;
    case kOutLeft: return p.x + p.w;
    case kOutRight: return p.w - p.x;
    case kOutBottom: return p.y + p.w;
    case kOutTop: return p.w - p.y;
    default: return 0.0f;
  }
}

void lerp_vertex(const ClipVertex& in, const ClipVertex& out, float t, int n, ClipVertex& r) {
  r.pos = in.pos + (out.pos - in.pos) * t;
  for (int i = 0; i < n; ++i) r.var[i] = in.var[i] + (out.var[i] - in.var[i]) * t;
}

}  // namespace


int clip_triangle(const ClipVertex& a, const ClipVertex& b, const ClipVertex& c, uint32_t planes,
                  const GuardBand& g, int varying_count, ClipVertex* out) {
  ClipVertex buf[2][kMaxClipVertices + 1];
  ClipVertex* src = buf[0];
  ClipVertex* dst = buf[1];
  src[0] = a;
  src[1] = b;
  src[2] = c;
  int n = 3;
  for (uint32_t bit = 1; bit <= kOutGuardTop && n > 0; bit <<= 1) {
    if (!(planes & bit)) continue;
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const ClipVertex& p = src[i];
      const ClipVertex& q = src[(i + 1) % n];
      const float dp = plane_distance(p.pos, bit, g), dq = plane_distance(q.pos, bit, g);
      const bool p_in = dp >= 0.0f, q_in = dq >= 0.0f;
      if (p_in) dst[m++] = p;
      if (p_in != q_in && m < kMaxClipVertices) {
        // Always from the inside vertex to the outside one: the same numbers for a shared edge.
        const ClipVertex& in = p_in ? p : q;
        const ClipVertex& ou = p_in ? q : p;
        const float din = p_in ? dp : dq, dout = p_in ? dq : dp;
        lerp_vertex(in, ou, din / (din - dout), varying_count, dst[m++]);
      }
    }
    n = m;
    std::swap(src, dst);
  }
  std::copy(src, src + n, out);
  return n;
}

}  // namespace tr
