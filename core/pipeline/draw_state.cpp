#include "pipeline/draw_state.h"

namespace tr {

const char* shading_name(ShadingMode m) {
  switch (m) {
    case ShadingMode::Unlit: return "unlit";
    case ShadingMode::Flat: return "flat";
    case ShadingMode::Gouraud: return "gouraud";
    case ShadingMode::Phong: return "phong";
  }
  return "?";
}

std::optional<ShadingMode> parse_shading(std::string_view name) {
  for (ShadingMode m : {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong})
    if (name == shading_name(m)) return m;
  return std::nullopt;
}

}  // namespace tr
