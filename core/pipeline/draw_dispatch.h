#pragma once
// Picks the pixel-loop specialisation a draw needs (shading mode x texture filter x projection x
// point lights), once per draw rather than per pixel. Shared by the scalar reference and the SIMD
// kernel: each passes its own `Kernel<Mode, Filter, Perspective, PointLights>::fn`. The helpers
// are static (internal linkage), as everything SIMD translation units include must be.
#include "draw_state.h"

namespace tr {

// Point lights are a parameter of Phong only (Gouraud and flat lighting are done before the raster
// stage), so the other modes have no point-light versions to compile.
template <template <ShadingMode, TexFilter, bool, bool> class Kernel, ShadingMode Mode, TexFilter Tex>
static inline auto select_projection(const DrawState& ds) {
  if constexpr (Mode == ShadingMode::Phong) {
    const bool points = ds.point_count > 0;
    if (ds.perspective) return points ? Kernel<Mode, Tex, true, true>::fn : Kernel<Mode, Tex, true, false>::fn;
    return points ? Kernel<Mode, Tex, false, true>::fn : Kernel<Mode, Tex, false, false>::fn;
  } else {
    return ds.perspective ? Kernel<Mode, Tex, true, false>::fn : Kernel<Mode, Tex, false, false>::fn;
  }
}

template <template <ShadingMode, TexFilter, bool, bool> class Kernel, ShadingMode Mode>
static inline auto select_filter(const DrawState& ds) {
  switch (ds.filter()) {
    case TexFilter::Nearest: return select_projection<Kernel, Mode, TexFilter::Nearest>(ds);
    case TexFilter::Bilinear: return select_projection<Kernel, Mode, TexFilter::Bilinear>(ds);
    case TexFilter::None: break;
  }
  return select_projection<Kernel, Mode, TexFilter::None>(ds);
}

template <template <ShadingMode, TexFilter, bool, bool> class Kernel>
static inline auto select_draw(const DrawState& ds) {
  switch (ds.mode) {
    case ShadingMode::Unlit: return select_filter<Kernel, ShadingMode::Unlit>(ds);
    case ShadingMode::Flat: return select_filter<Kernel, ShadingMode::Flat>(ds);
    case ShadingMode::Gouraud: return select_filter<Kernel, ShadingMode::Gouraud>(ds);
    case ShadingMode::Phong: break;
  }
  return select_filter<Kernel, ShadingMode::Phong>(ds);
}

}  // namespace tr
