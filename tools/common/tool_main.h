#pragma once
// Shared scaffolding for vc3d's command-line tools: one try/catch around a tool's run(), the
// common options (--config, --set, --output-dir, --threads), config loading and thread setup.
//
// Exit codes: 0 success (and --help); 2 bad usage or bad input (one line on stderr); 1 anything
// unexpected.

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "config.h"

namespace vc3d::tools {

/// Bad usage or input detected by a tool itself; reported as one line, exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The options every tool takes. Fill with add_common_options(), then call load_config().
struct CommonOptions {
  std::filesystem::path config_path;     // --config FILE.yaml
  std::vector<std::string> overrides;    // --set key.sub=value (repeatable)
  std::filesystem::path output_dir;      // --output-dir DIR
  int threads = 0;                       // --threads N (0: all hardware threads)
};

/// Adds --config, --set, --output-dir and --threads to `app` (or a subcommand).
/// `config_required` makes --config mandatory; `output_required` likewise for --output-dir.
void add_common_options(CLI::App& app, CommonOptions& options, bool config_required = true,
                        bool output_required = true);

/// Loads the YAML named by options.config_path (or `fallback_yaml` text when no --config was
/// given and the fallback is non-empty), applies the --set overrides, and returns it.
/// Throws UsageError for a missing or malformed file or a malformed override.
Config load_config(const CommonOptions& options, const std::string& fallback_yaml = "");

/// Creates the output folder and writes `config` to <output_dir>/config.yaml atomically, and the
/// tool's command line (as tool_main saw it) to <output_dir>/command.txt for the report.
/// Call after every key the tool reads has been read (so defaults are recorded) and after
/// Config::check_all_used().
void write_resolved_config(const CommonOptions& options, const Config& config);

/// Sets libtorch's intra-op threads and OpenMP's thread count (0: hardware concurrency) and
/// returns the number in use.
int configure_threads(int requested);

/// Path of a file shipped in the project's data/ folder: $VC3D_DATA_DIR when set, else the
/// installed <prefix>/share/vc3d, else the source tree's data/ (the build-tree default).
std::filesystem::path data_path(const std::string& relative);

/// Runs `run` inside the shared error handling and maps exceptions onto exit codes.
/// `run` receives the parsed app; CLI11 parse errors (including --help) are handled here.
int tool_main(CLI::App& app, int argc, char** argv, const std::function<int()>& run);

}  // namespace vc3d::tools
