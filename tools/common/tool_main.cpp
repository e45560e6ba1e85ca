#include "tool_main.h"

#include <cstdlib>
#include <iostream>
#include <thread>

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <omp.h>

#include "vc3d/common/atomic_file.h"

namespace vc3d::tools {
namespace {

std::string one_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text) {
    if (c == '\n') c = ' ';
  }
  return text;
}

// The command line of this process, recorded by tool_main for command.txt.
std::string& command_line() {
  static std::string line;
  return line;
}

std::string shell_quote(const std::string& arg) {
  if (!arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789-_./=:,+@") == std::string::npos) {
    return arg;
  }
  std::string quoted = "'";
  for (char c : arg) quoted += (c == '\'' ? std::string("'\\''") : std::string(1, c));
  return quoted + "'";
}

}  // namespace

void add_common_options(CLI::App& app, CommonOptions& options, bool config_required,
                        bool output_required) {
  auto* config = app.add_option("--config", options.config_path, "YAML config (see configs/)");
  if (config_required) config->required();
  app.add_option("--set", options.overrides,
                 "Override a config field, key.sub=value (repeatable)")
      ->allow_extra_args(false);
  auto* out = app.add_option("--output-dir", options.output_dir,
                             "Folder for every output (the resolved config is written there too)");
  if (output_required) out->required();
  app.add_option("--threads", options.threads, "Worker threads (0: all cores)")
      ->check(CLI::NonNegativeNumber);
}

Config load_config(const CommonOptions& options, const std::string& fallback_yaml) {
  Config config = !options.config_path.empty()
                      ? Config::from_file(options.config_path)
                      : Config::from_string(fallback_yaml, "built-in default config");
  for (const auto& assignment : options.overrides) config.set(assignment);
  return config;
}

void write_resolved_config(const CommonOptions& options, const Config& config) {
  write_text_atomically(options.output_dir / "config.yaml", config.to_yaml());
  if (!command_line().empty()) {
    write_text_atomically(options.output_dir / "command.txt", command_line() + "\n");
  }
}

std::filesystem::path data_path(const std::string& relative) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("VC3D_DATA_DIR"); env && *env) return fs::path(env) / relative;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "vc3d" / relative;
    if (fs::exists(installed)) return installed;
  }
  return fs::path(VC3D_DATA_DIR) / relative;
}

int configure_threads(int requested) {
  int n = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  if (n <= 0) n = 1;
  at::set_num_threads(n);
  omp_set_num_threads(n);
  return n;
}

int tool_main(CLI::App& app, int argc, char** argv, const std::function<int()>& run) {
  const std::string name = app.get_name();
  command_line().clear();
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (i == 0) arg = std::filesystem::path(arg).filename().string();
    command_line() += (i ? " " : "") + shell_quote(arg);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::cerr << name << ": " << one_line(e.what()) << " (see --help)\n";
    return 2;
  }
  try {
    return run();
  } catch (const UsageError& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
  } catch (const ConfigError& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
  } catch (const c10::Error& e) {
    std::cerr << name << ": " << one_line(e.what_without_backtrace()) << "\n";
  } catch (const YAML::Exception& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
  } catch (const std::runtime_error& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
  } catch (const std::exception& e) {
    std::cerr << name << ": internal error: " << one_line(e.what()) << "\n";
    return 1;
  }
  return 2;
}

}  // namespace vc3d::tools
