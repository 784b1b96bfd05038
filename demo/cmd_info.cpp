// `tilerast info`: what this CPU supports and what tilerast will use.
#include <cstdio>
#include <filesystem>
#include <string>

#include "commands.h"
#include "options.h"
#include "scene/canonical_scenes.h"

namespace tr::cli {

Command add_info_command(CLI::App& app) {
  auto o = std::make_shared<CommonOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Print the CPU's ISA support, the chosen backend, threads and tile size");
  o->add_engine_to(*cmd);  // (what would change its answers; it had taken --shading and the like too)
  return [o] {
    const RendererConfig cfg = o->renderer_config();
    Renderer r(cfg);
    std::printf("version:   tilerast %s\n", TILERAST_VERSION);
    std::printf("cpu isa:   %s\n", cpu_isa_summary().c_str());
    std::string backends;
    for (Backend b : supported_backends()) backends += std::string(backends.empty() ? "" : " ") + backend_name(b);
    std::printf("backends:  %s", backends.c_str());
    std::printf("\nbackend:   %s\nthreads:   %d\ntile size: %d at 1920x1080, %d at 240x134\n", backend_name(r.backend()),
                r.threads(), r.tile_size_for(1920, 1080), r.tile_size_for(240, 134));
    const std::string assets = default_asset_dir();
    std::error_code ec;
    std::printf("assets:    %s%s\n", assets.c_str(), std::filesystem::is_directory(assets, ec) ? "" : " (not found)");
    return 0;
  };
}

}  // namespace tr::cli
