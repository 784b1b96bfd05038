// `tilerast info`: what this CPU supports and what tilerast will use.
#include <cstdio>

#include "commands.h"
#include "options.h"
#include "scene/canonical_scenes.h"

namespace tr::cli {

Command add_info_command(CLI::App& app) {
  auto o = std::make_shared<CommonOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Print the CPU's ISA support, the chosen backend, threads and tile size");
  o->add_to(*cmd);
  return [o] {
    const RendererConfig cfg = o->renderer_config();
    Renderer r(cfg);
    std::printf("cpu isa:   %s\n", cpu_isa_summary().c_str());
    std::printf("backends:  ");
    for (Backend b : supported_backends()) std::printf("%s ", backend_name(b));
    std::printf("\nbackend:   %s\nthreads:   %d\ntile size: %d at 1920x1080, %d at 240x134\n", backend_name(r.backend()),
                r.threads(), r.tile_size_for(1920, 1080), r.tile_size_for(240, 134));
    std::printf("assets:    %s\n", default_asset_dir().c_str());
    return 0;
  };
}

}  // namespace tr::cli
