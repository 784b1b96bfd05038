#pragma once
// The `tilerast` program's subcommands. Each registers its options on the CLI11 app and returns the
// function that runs it (exit status).
#include <functional>

#include <CLI/CLI.hpp>

namespace tr::cli {

using Command = std::function<int()>;

Command add_render_command(CLI::App& app);
Command add_info_command(CLI::App& app);
Command add_demo_command(CLI::App& app);
Command add_check_command(CLI::App& app);

// Parses "WxH" (e.g. 1920x1080). Throws CLI::ValidationError with a clear message.
void parse_size(const std::string& text, int& width, int& height);

}  // namespace tr::cli
