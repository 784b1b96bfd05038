#pragma once
// The per-pixel arithmetic of the reference, one fragment at a time. This is the specification:
// simd/kernel.inl performs the same IEEE operations in the same order on 4, 8 or 16 lanes.
#include <cmath>
#include <cstdint>

#include "draw_state.h"

namespace tr::ref {

// Float to int32 with the x86 cvttps2dq rule: truncate toward zero; NaN and out-of-range values give
// INT32_MIN. C++'s cast is undefined for those, and the SIMD instructions behave like this.
inline int32_t cvtt(float f) {
  if (f >= -2147483648.0f && f < 2147483648.0f) return static_cast<int32_t>(f);
  return INT32_MIN;
}

// max(x, 0) as MAXPS computes it: NaN gives 0.
inline float max0(float x) { return x > 0.0f ? x : 0.0f; }
inline float clamp01(float x) {
  x = max0(x);
  return x < 1.0f ? x : 1.0f;
}
inline int32_t clamp_int(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : (v > hi ? hi : v); }

// Nearest texel with repeat wrap; v = 0 is the bottom row of the image.
inline uint32_t sample_nearest(const DrawState& ds, float u, float v) {
  const float uf = u - std::floor(u), vf = v - std::floor(v);
  const int32_t tx = clamp_int(cvtt(uf * ds.tex_wf), 0, ds.tex_w - 1);
  const int32_t ty = clamp_int(cvtt(vf * ds.tex_hf), 0, ds.tex_h - 1);
  return ds.texels[static_cast<std::size_t>(ds.tex_h - 1 - ty) * ds.tex_w + tx];
}

inline constexpr float kInv255 = 1.0f / 255.0f;

// Bilinear with repeat wrap, texel centres at (i + 0.5) / size: the base colour in [0, 1].
// Each lerp is a + (b - a) * t; rows first, then columns.
inline void sample_bilinear(const DrawState& ds, float u, float v, float base[3]) {
  const float su = (u - std::floor(u)) * ds.tex_wf - 0.5f, sv = (v - std::floor(v)) * ds.tex_hf - 0.5f;
  const float fu = std::floor(su), fv = std::floor(sv);
  const float au = su - fu, av = sv - fv;
  auto wrap = [](int32_t i, int32_t n, int32_t& i0, int32_t& i1) {
    i0 = i < 0 ? n - 1 : (i > n - 1 ? n - 1 : i);  // -1 (and NaN's INT32_MIN) wraps to the last texel
    i1 = i0 + 1 > n - 1 ? 0 : i0 + 1;
  };
  int32_t x0, x1, y0, y1;
  wrap(cvtt(fu), ds.tex_w, x0, x1);
  wrap(cvtt(fv), ds.tex_h, y0, y1);
  const std::size_t r0 = static_cast<std::size_t>(ds.tex_h - 1 - y0) * ds.tex_w, r1 = static_cast<std::size_t>(ds.tex_h - 1 - y1) * ds.tex_w;
  const uint32_t t00 = ds.texels[r0 + x0], t10 = ds.texels[r0 + x1], t01 = ds.texels[r1 + x0], t11 = ds.texels[r1 + x1];
  for (int c = 0; c < 3; ++c) {
    const int sh = 8 * c;
    const float c00 = static_cast<float>((t00 >> sh) & 0xff), c10 = static_cast<float>((t10 >> sh) & 0xff);
    const float c01 = static_cast<float>((t01 >> sh) & 0xff), c11 = static_cast<float>((t11 >> sh) & 0xff);
    const float top = c00 + (c10 - c00) * au, bottom = c01 + (c11 - c01) * au;
    base[c] = (top + (bottom - top) * av) * kInv255;
  }
}

// One channel: base * k, clamped, to 0..255 rounded to nearest.
inline uint32_t channel_byte(float base, float k) { return static_cast<uint32_t>(cvtt(clamp01(base * k) * 255.0f + 0.5f)); }

// Lambert term for a (not necessarily unit) normal n and unit light direction l, given
// inv_len = 1 / |n|:  max(0, (n . l) * inv_len).
inline float lambert(const float n[3], const float l[3], float inv_len) {
  return max0((n[0] * l[0] + n[1] * l[1] + n[2] * l[2]) * inv_len);
}

// Lighting factor k (per channel) for a world-space normal and position, all lights summed.
inline void light_factor(const DrawState& ds, const float n[3], const float p[3], bool point_lights, float k[3]) {
  const float inv_len = 1.0f / std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  k[0] = ds.ambient[0];
  k[1] = ds.ambient[1];
  k[2] = ds.ambient[2];
  for (int i = 0; i < ds.dir_count; ++i) {
    const float lam = lambert(n, ds.dir[i], inv_len);
    for (int c = 0; c < 3; ++c) k[c] = k[c] + ds.dir_scale[i][c] * lam;
  }
  if (point_lights) {
    for (int i = 0; i < ds.point_count; ++i) {
      float l[3] = {ds.point_pos[i][0] - p[0], ds.point_pos[i][1] - p[1], ds.point_pos[i][2] - p[2]};
      const float inv_l = 1.0f / std::sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
      l[0] = l[0] * inv_l;
      l[1] = l[1] * inv_l;
      l[2] = l[2] * inv_l;
      const float lam = lambert(n, l, inv_len);
      for (int c = 0; c < 3; ++c) k[c] = k[c] + ds.point_scale[i][c] * lam;
    }
  }
}

}  // namespace tr::ref
