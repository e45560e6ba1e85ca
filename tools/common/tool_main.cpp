#include "tool_main.h"

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <new>
#include <optional>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <unistd.h>

#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <omp.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/version.h"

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

// The run folder this process claimed with begin_run().
struct RunFolder {
  std::filesystem::path dir, lock;
  std::string tool;
};
std::optional<RunFolder>& current_run() {
  static std::optional<RunFolder> run;
  return run;
}
std::string& tool_name() {
  static std::string name;
  return name;
}

constexpr const char* kLockName = ".vc3d.lock";

bool process_alive(long pid) {
  if (pid <= 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

long read_pid(const std::filesystem::path& lock) {
  std::ifstream in(lock);
  long pid = 0;
  in >> pid;
  return in ? pid : 0;
}

// Creates `lock` holding this process's PID; a lock of a dead process is replaced.
void take_lock(const std::filesystem::path& dir, const std::filesystem::path& lock) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int fd = ::open(lock.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd >= 0) {
      const std::string text = std::to_string(::getpid()) + "\n";
      const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
      ::close(fd);
      if (!ok) throw std::runtime_error("cannot write the lock file " + lock.string());
      return;
    }
    if (errno != EEXIST) {
      throw std::runtime_error("cannot create the lock file " + lock.string() + ": " + std::strerror(errno));
    }
    const long pid = read_pid(lock);
    if (pid == ::getpid()) return;
    if (process_alive(pid)) {
      throw UsageError("--output-dir " + dir.string() + " is in use by another run (PID " +
                       std::to_string(pid) + ", lock file " + lock.string() +
                       "); wait for it to finish or choose another folder");
    }
    std::error_code ignored;
    std::filesystem::remove(lock, ignored);  // stale: its process is gone
  }
  throw UsageError("--output-dir " + dir.string() + ": cannot take the lock " + lock.string());
}

void release_lock() {
  auto& run = current_run();
  if (!run) return;
  vc3d::set_exit_cleanup_path("");
  if (read_pid(run->lock) == ::getpid()) {
    std::error_code ignored;
    std::filesystem::remove(run->lock, ignored);
  }
}

// A failure after begin_run: the folder keeps one error.txt, not a run's config and command.
void record_failure(const std::string& line) {
  auto& run = current_run();
  if (!run) return;
  std::error_code ignored;
  std::filesystem::remove(run->dir / "config.yaml", ignored);
  std::filesystem::remove(run->dir / "command.txt", ignored);
  try {
    write_text_atomically(run->dir / "error.txt", line + "\n");
  } catch (const std::exception&) {
    // The disk may be the failure; the message is on stderr anyway.
  }
}

std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

const char* const kExitCodesHelp =
    "Exit codes: 0 success; 2 bad usage or input (one line on stderr, nothing written); "
    "1 runtime failure (I/O, out of memory; leaves <output-dir>/error.txt); "
    "130 interrupted by SIGINT, 143 by SIGTERM (training saves a checkpoint and prints how to "
    "resume; a second signal exits at once).";

CLI::Validator integer_range(long long lo, long long hi) {
  const std::string expected =
      "expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, expected](std::string& input) -> std::string {
        long long value = 0;
        std::size_t used = 0;
        try {
          value = std::stoll(input, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != input.size()) return "'" + input + "' is not an integer; " + expected;
        if (value < lo || value > hi) return input + " is out of range; " + expected;
        return {};
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

CLI::Validator number_range(double lo, double hi) {
  const std::string expected = "expected a number from " + format_number(lo) + " to " + format_number(hi);
  return CLI::Validator(
      [lo, hi, expected](std::string& input) -> std::string {
        double value = 0;
        std::size_t used = 0;
        try {
          value = std::stod(input, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != input.size()) return "'" + input + "' is not a number; " + expected;
        if (!(value >= lo && value <= hi)) return input + " is out of range; " + expected;
        return {};
      },
      "NUMBER in [" + format_number(lo) + ", " + format_number(hi) + "]");
}

void check_count(const std::string& what, long long value, long long lo, long long hi) {
  if (value < lo || value > hi) {
    throw UsageError(what + " is " + std::to_string(value) + "; expected an integer from " +
                     std::to_string(lo) + " to " + std::to_string(hi));
  }
}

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
      ->check(integer_range(0, 1024));
  app.add_flag("--overwrite", options.overwrite,
               "Replace a previous run in --output-dir (refused without it)");
}

void begin_run(const CommonOptions& options, const Config& config, const RunStart& start) {
  namespace fs = std::filesystem;
  if (current_run()) throw std::logic_error("begin_run called twice");
  const fs::path dir = options.output_dir;
  if (dir.empty()) throw UsageError("--output-dir is required");
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw UsageError("--output-dir " + dir.string() + " exists and is not a folder");
  }
  const bool existed = fs::exists(dir, ec);
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create --output-dir " + dir.string() + ": " + ec.message());
  const fs::path lock = dir / kLockName;
  take_lock(dir, lock);
  current_run() = RunFolder{dir, lock, tool_name()};
  vc3d::set_exit_cleanup_path(lock.string());
  try {
    std::vector<fs::path> entries;
    for (const auto& entry : fs::directory_iterator(dir)) {
      // The lock, and the error.txt of a failed attempt alone, do not make the folder a run.
      const auto name = entry.path().filename();
      if (name != kLockName && name != "error.txt") entries.push_back(entry.path());
    }
    // A failed run's partial outputs sit beside its error.txt: --overwrite may replace them.
    const bool is_run = fs::exists(dir / "config.yaml") || fs::exists(dir / "command.txt") ||
                        fs::exists(dir / "error.txt");
    if (!entries.empty() && !start.resume) {
      if (!options.overwrite) {
        throw UsageError("--output-dir " + dir.string() + " already holds " +
                         (is_run ? std::string("a run") : std::string("files")) +
                         "; add --overwrite to replace it" +
                         (start.resume_hint.empty() ? "" : ", " + start.resume_hint) +
                         ", or choose another folder");
      }
      if (!is_run) {
        throw UsageError("--output-dir " + dir.string() +
                         " holds files that are not a vc3d run (no config.yaml); --overwrite "
                         "replaces runs only: choose an empty or new folder");
      }
      for (const auto& entry : entries) fs::remove_all(entry);
    }
    fs::remove(dir / "error.txt", ec);
    write_resolved_config(options, config);
  } catch (...) {
    release_lock();
    current_run().reset();
    if (!existed) fs::remove(dir, ec);  // only removes it when empty
    throw;
  }
}

bool run_started() { return current_run().has_value(); }

std::string resume_command() {
  std::string command = command_line();
  if (command.find(" --resume") == std::string::npos) command += " --resume";
  return command;
}

vc3d::Interrupted interrupted_with_checkpoint(const std::string& where,
                                              const std::filesystem::path& checkpoint) {
  const int sig = vc3d::interrupt_signal() ? vc3d::interrupt_signal() : SIGINT;
  const std::string command = resume_command();
  const std::string name = sig == SIGTERM ? "SIGTERM" : sig == SIGINT ? "SIGINT" : "signal " + std::to_string(sig);
  return vc3d::Interrupted(sig, "interrupted by " + name + " at " + where + "; checkpoint saved to " +
                                    checkpoint.string() + "; resume with: " + command);
}

Config load_config(const CommonOptions& options, const std::string& fallback_yaml) {
  Config config = !options.config_path.empty()
                      ? Config::from_file(config_path(options.config_path))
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

std::filesystem::path config_path(const std::filesystem::path& given) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (given.empty() || fs::exists(given, ec) || given.is_absolute()) return given;
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("VC3D_CONFIG_DIR"); env && *env) dirs.emplace_back(env);
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back(exe.parent_path().parent_path() / "share" / "vc3d" / "configs");
  dirs.emplace_back(VC3D_CONFIG_DIR);
  // "configs/x.yaml" (as the docs write it) and "x.yaml" both name configs/x.yaml.
  fs::path below = given;
  if (auto it = given.begin(); it != given.end() && *it == "configs") {
    below.clear();
    for (++it; it != given.end(); ++it) below /= *it;
  }
  std::string looked = "./" + given.string();
  for (const auto& dir : dirs) {
    for (const fs::path& candidate : {dir / below, dir / given.filename()}) {
      if (fs::is_regular_file(candidate, ec)) return candidate;
    }
    looked += ", " + (dir / below).string();
  }
  throw ConfigError("config file '" + given.string() + "' not found (looked in " + looked + ")");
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
  const std::string name =
      argc > 0 ? std::filesystem::path(argv[0]).filename().string() : app.get_name();
  tool_name() = name;
  command_line().clear();
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (i == 0) arg = std::filesystem::path(arg).filename().string();
    command_line() += (i ? " " : "") + shell_quote(arg);
  }
  app.set_version_flag("--version", name + " " + VC3D_VERSION, "Print the version and exit");
  app.footer(kExitCodesHelp);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) sub->footer(kExitCodesHelp);
  vc3d::install_interrupt_handlers();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::cerr << name << ": " << one_line(e.what()) << " (see --help)\n";
    return 2;
  }
  // Bad input is 2 wherever it is found; other failures are 2 while the tool is still reading
  // its inputs (before begin_run), 1 once the run has started.
  int code = 0;
  std::string line;
  try {
    code = run();
  } catch (const vc3d::Interrupted& e) {
    std::cerr << name << ": " << one_line(e.what()) << "\n";
    release_lock();
    current_run().reset();
    return e.exit_code();
  } catch (const UsageError& e) {
    line = one_line(e.what()), code = 2;
  } catch (const ConfigError& e) {
    line = one_line(e.what()), code = 2;
  } catch (const std::invalid_argument& e) {
    line = one_line(e.what()), code = 2;
  } catch (const vc3d::InputError& e) {
    line = one_line(e.what()), code = 2;
  } catch (const YAML::Exception& e) {
    line = one_line(e.what()), code = 2;
  } catch (const std::bad_alloc&) {
    line = "out of memory", code = 1;
  } catch (const c10::Error& e) {
    line = one_line(e.what_without_backtrace());
    const bool oom = line.find("can't allocate memory") != std::string::npos;
    if (oom) line = "out of memory: " + line;
    code = run_started() || oom ? 1 : 2;
  } catch (const std::runtime_error& e) {
    line = one_line(e.what()), code = run_started() ? 1 : 2;
  } catch (const std::exception& e) {
    line = "internal error: " + one_line(e.what()), code = 1;
  }
  if (code != 0 && !line.empty()) {
    std::cerr << name << ": " << line << "\n";
    record_failure(name + ": " + line);
  }
  release_lock();
  current_run().reset();
  return code;
}

}  // namespace vc3d::tools
