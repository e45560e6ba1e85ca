// Local launcher of data-parallel ranks (local_launch.h): fork/exec with the launch variables,
// signal forwarding, and failure propagation.
#include "vc3d/learning/local_launch.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "vc3d/common/clock.h"

extern char** environ;

namespace vc3d::learning {
namespace {

// The ranks' PIDs, for the signal handler (async-signal-safe reads only).
constexpr int kMaxRanks = 1024;
pid_t g_children[kMaxRanks];
std::atomic<int> g_child_count{0};
std::atomic<int> g_forwarded{0};  // the last signal forwarded to the ranks, 0: none

void forward_signal(int sig) {
  g_forwarded.store(sig);
  const int n = g_child_count.load();
  for (int i = 0; i < n; ++i) {
    if (g_children[i] > 0) ::kill(g_children[i], sig);
  }
}

// The variables the launcher sets; inherited values of these are dropped.
const char* const kSetVariables[] = {"MASTER_ADDR", "MASTER_PORT", "RANK", "WORLD_SIZE",
                                     "LOCAL_RANK", "LOCAL_WORLD_SIZE", "OMP_NUM_THREADS"};

bool is_set_variable(const char* entry) {
  for (const char* name : kSetVariables) {
    const std::size_t n = std::strlen(name);
    if (std::strncmp(entry, name, n) == 0 && entry[n] == '=') return true;
  }
  return false;
}

// "exited with code 3" / "was killed by signal 9 (Killed)"; code: exit status or 128 + signal.
std::string describe_status(int status, int& code) {
  if (WIFEXITED(status)) {
    code = WEXITSTATUS(status);
    return "exited with code " + std::to_string(code);
  }
  const int sig = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  code = 128 + sig;
  const char* name = sig ? ::strsignal(sig) : nullptr;
  return "was killed by signal " + std::to_string(sig) + (name ? std::string(" (") + name + ")" : "");
}

// Restores the previous SIGINT/SIGTERM dispositions and clears the child table on scope exit.
struct SignalForwarding {
  struct sigaction old_int {}, old_term {};
  SignalForwarding() {
    struct sigaction sa {};
    sa.sa_handler = forward_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: waitpid returns EINTR and the loop re-checks
    ::sigaction(SIGINT, &sa, &old_int);
    ::sigaction(SIGTERM, &sa, &old_term);
  }
  ~SignalForwarding() {
    ::sigaction(SIGINT, &old_int, nullptr);
    ::sigaction(SIGTERM, &old_term, nullptr);
    g_child_count.store(0);
    g_forwarded.store(0);
  }
};

}  // namespace

void validate(const LocalLaunchOptions& options) {
  if (options.nproc < 1 || options.nproc > kMaxRanks) {
    throw std::invalid_argument("--nproc is " + std::to_string(options.nproc) +
                                "; expected 1 to " + std::to_string(kMaxRanks));
  }
  if (options.threads_per_rank < 0 || options.threads_per_rank > 1024) {
    throw std::invalid_argument("threads per rank is " + std::to_string(options.threads_per_rank) +
                                "; expected 0 (share the cores) to 1024");
  }
  if (options.master_port < 0 || options.master_port > 65535) {
    throw std::invalid_argument("master port is " + std::to_string(options.master_port) +
                                "; expected 0 (a free port) to 65535");
  }
  if (options.master_addr.empty()) {
    throw std::invalid_argument("master address is empty; expected a host name or address");
  }
  if (!(options.grace_seconds >= 0)) {
    throw std::invalid_argument("grace period is " + std::to_string(options.grace_seconds) +
                                " s; expected >= 0");
  }
}

int free_tcp_port(const std::string& address) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error(std::string("free_tcp_port: socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = 0;
  if (::inet_pton(AF_INET, address == "localhost" ? "127.0.0.1" : address.c_str(),
                  &addr.sin_addr) != 1) {
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
  }
  socklen_t len = sizeof(addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("free_tcp_port: cannot bind a socket on " + address + ": " + why);
  }
  ::close(fd);
  return ntohs(addr.sin_port);
}

bool launched_as_rank() { return std::getenv("RANK") || std::getenv("WORLD_SIZE"); }

std::vector<std::string> arguments_without(int argc, const char* const* argv,
                                           const std::string& name) {
  std::vector<std::string> out;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == name) {
      ++i;  // and its value
      continue;
    }
    if (arg.rfind(name + "=", 0) == 0) continue;
    out.push_back(arg);
  }
  return out;
}

LocalLaunchResult launch_local_ranks(const std::vector<std::string>& args,
                                     const LocalLaunchOptions& options) {
  validate(options);
  const int n = options.nproc;
  int threads = options.threads_per_rank;
  if (threads == 0) {
    const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    threads = std::max(1, cores / n);
  }
  std::string exe = options.executable.string();
  if (exe.empty()) {
    std::error_code ec;
    exe = std::filesystem::read_symlink("/proc/self/exe", ec).string();
    if (ec || exe.empty()) throw std::runtime_error("launcher: cannot find this executable (/proc/self/exe)");
  }
  const int port = options.master_port ? options.master_port : free_tcp_port(options.master_addr);

  // Arguments and environments are built before any fork (only async-signal-safe calls after).
  std::vector<std::string> argv_text{exe};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  if (!options.threads_flag.empty()) {
    const bool given = std::any_of(args.begin(), args.end(), [&](const std::string& a) {
      return a == options.threads_flag || a.rfind(options.threads_flag + "=", 0) == 0;
    });
    if (!given) {
      argv_text.push_back(options.threads_flag);
      argv_text.push_back(std::to_string(threads));
    }
  }
  std::vector<char*> argv_ptrs;
  for (auto& a : argv_text) argv_ptrs.push_back(a.data());
  argv_ptrs.push_back(nullptr);

  std::vector<std::string> base_env;
  for (char** e = environ; *e; ++e) {
    if (!is_set_variable(*e)) base_env.emplace_back(*e);
  }
  base_env.push_back("MASTER_ADDR=" + options.master_addr);
  base_env.push_back("MASTER_PORT=" + std::to_string(port));
  base_env.push_back("WORLD_SIZE=" + std::to_string(n));
  base_env.push_back("LOCAL_WORLD_SIZE=" + std::to_string(n));
  base_env.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
  std::vector<std::vector<std::string>> env_text(n, base_env);
  std::vector<std::vector<char*>> env_ptrs(n);
  for (int r = 0; r < n; ++r) {
    env_text[r].push_back("RANK=" + std::to_string(r));
    env_text[r].push_back("LOCAL_RANK=" + std::to_string(r));
    for (auto& e : env_text[r]) env_ptrs[r].push_back(e.data());
    env_ptrs[r].push_back(nullptr);
  }

  LocalLaunchResult result;
  result.rank_exit_codes.assign(n, 0);
  std::vector<pid_t> pids(n, -1);
  std::vector<bool> running(n, false);
  const pid_t launcher = ::getpid();
  const auto start = common::Clock::now();
  SignalForwarding forwarding;

  auto kill_all = [&](int sig) {
    for (int r = 0; r < n; ++r) {
      if (running[r]) ::kill(pids[r], sig);
    }
  };
  for (int r = 0; r < n; ++r) {
    const pid_t pid = ::fork();
    if (pid < 0) {
      const std::string why = std::strerror(errno);
      kill_all(SIGKILL);
      for (int k = 0; k < r; ++k) ::waitpid(pids[k], nullptr, 0);
      throw std::runtime_error("launcher: cannot start rank " + std::to_string(r) + ": " + why);
    }
    if (pid == 0) {
      ::setpgid(0, 0);
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != launcher) ::_exit(127);
      struct sigaction dfl {};
      dfl.sa_handler = SIG_DFL;
      ::sigaction(SIGINT, &dfl, nullptr);
      ::sigaction(SIGTERM, &dfl, nullptr);
      ::execve(argv_ptrs[0], argv_ptrs.data(), env_ptrs[r].data());
      const char msg[] = "launcher: cannot execute the rank's program\n";
      (void)!::write(2, msg, sizeof(msg) - 1);
      ::_exit(127);
    }
    pids[r] = pid;
    running[r] = true;
    g_children[r] = pid;
    g_child_count.store(r + 1);
  }

  int alive = n;
  bool stopping = false;
  auto stop_deadline = std::chrono::steady_clock::time_point::max();
  bool killed = false;
  while (alive > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, stopping ? WNOHANG : 0);
    if (pid < 0) {
      if (errno == EINTR) continue;  // a forwarded signal
      break;                         // ECHILD: none left
    }
    if (pid == 0) {  // stopping: poll until the grace period ends
      if (!killed && std::chrono::steady_clock::now() >= stop_deadline) {
        kill_all(SIGKILL);
        killed = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    const auto it = std::find(pids.begin(), pids.end(), pid);
    if (it == pids.end()) continue;  // not one of ours
    const int r = static_cast<int>(it - pids.begin());
    running[r] = false;
    g_children[r] = -1;
    --alive;
    int code = 0;
    const std::string how = describe_status(status, code);
    result.rank_exit_codes[r] = code;
    if (code != 0 && result.failed_rank < 0) {
      result.failed_rank = r;
      result.exit_code = code;
      result.message = "rank " + std::to_string(r) + " of " + std::to_string(n) + " " + how;
      // After a forwarded signal the others are stopping by themselves (saving their state): a
      // second signal would cut that short.
      if (alive > 0 && g_forwarded.load() == 0) {
        result.message += "; stopping the other ranks";
        kill_all(SIGTERM);
        stopping = true;
        stop_deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(options.grace_seconds * 1000));
      }
    }
  }
  result.seconds = common::seconds_since(start);
  return result;
}

}  // namespace vc3d::learning
