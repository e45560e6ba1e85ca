#pragma once
// Shared scaffolding for vc3d's command-line tools: one try/catch around a tool's run(), the
// common options (--config, --set, --output-dir, --threads, --overwrite), config loading, thread
// setup, and the run folder (begin_run: lock, overwrite rule, config.yaml and command.txt).
//
// Exit codes (kExitCodesHelp, printed in every --help):
//   0    success (and --help, --version)
//   2    bad usage or bad input: an option, a config key, an input file (one line on stderr)
//   1    runtime failure once the run has started: I/O (disk full, permissions), out of memory,
//        an internal error
//   130  interrupted by SIGINT (Ctrl-C), 143 by SIGTERM: training saved a checkpoint first
// Before begin_run() nothing is written, and every failure is about the inputs (2). After it,
// a failure leaves <output-dir>/error.txt (one line) and removes config.yaml and command.txt,
// so the folder does not look like a finished run.

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "config.h"
#include "vc3d/common/interrupt.h"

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
  bool overwrite = false;                // --overwrite: replace a previous run in --output-dir
};

/// The exit codes, as printed at the end of every tool's --help.
extern const char* const kExitCodesHelp;

/// CLI11 check: an integer in [lo, hi]; the message says the range in plain numbers
/// ("--threads: -3 is not allowed; expected an integer from 0 to 1024").
CLI::Validator integer_range(long long lo, long long hi);
/// CLI11 check: a number in [lo, hi] (plain-number message).
CLI::Validator number_range(double lo, double hi);
/// Throws UsageError "<what> is <value>; expected <lo>..<hi>" unless lo <= value <= hi.
void check_count(const std::string& what, long long value, long long lo, long long hi);

/// How begin_run treats an --output-dir that already holds a run.
struct RunStart {
  bool resume = false;        // continuing the run in the folder (training's --resume)
  std::string resume_hint;    // for the refusal message, e.g. "or --resume to continue it"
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

/// Starts the run in options.output_dir, once every input and option has been validated:
/// - refuses (UsageError) a folder locked by another live process, naming its PID;
/// - refuses a folder that holds files unless start.resume, or options.overwrite and the folder
///   is a vc3d run (it has config.yaml or command.txt; its contents are then removed);
/// - takes the lock <output_dir>/.vc3d.lock (released when the tool exits; a stale lock of a
///   dead process is replaced), then writes config.yaml and command.txt as
///   write_resolved_config() does.
/// After it, tool_main maps runtime failures to exit code 1 and leaves error.txt.
void begin_run(const CommonOptions& options, const Config& config, const RunStart& start = {});

/// True once begin_run() has claimed the output folder in this process.
bool run_started();

/// The line a tool prints after an interrupted training, and the exception that carries it:
/// "<tool>: interrupted by SIGTERM at <where>; checkpoint <path>; resume with: <command>".
/// The command is this process's own command line with `--resume` appended (when absent).
vc3d::Interrupted interrupted_with_checkpoint(const std::string& where,
                                              const std::filesystem::path& checkpoint);

/// This process's command line with `--resume` appended (when absent): how to continue it.
std::string resume_command();

/// Sets libtorch's intra-op threads and OpenMP's thread count (0: hardware concurrency) and
/// returns the number in use.
int configure_threads(int requested);

/// The recipe file `given` (--config) names: `given` itself when it exists; else, for a relative
/// path, the file of that name (or that path below configs/) in $VC3D_CONFIG_DIR when set, in the
/// installed <prefix>/share/vc3d/configs, and in the source tree's configs/ (the build-tree
/// default), in that order. Throws ConfigError listing the places looked in when none has it.
std::filesystem::path config_path(const std::filesystem::path& given);

/// Path of a file shipped in the project's data/ folder: $VC3D_DATA_DIR when set, else the
/// installed <prefix>/share/vc3d, else the source tree's data/ (the build-tree default).
std::filesystem::path data_path(const std::string& relative);

/// Runs `run` inside the shared error handling and maps exceptions onto exit codes.
/// `run` receives the parsed app; CLI11 parse errors (including --help) are handled here.
/// Adds --version (the project's version) and the exit-code footer to `app` and its
/// subcommands, and installs the SIGINT/SIGTERM handlers (vc3d/common/interrupt.h).
int tool_main(CLI::App& app, int argc, char** argv, const std::function<int()>& run);

}  // namespace vc3d::tools
