// libFuzzer target: the tools' YAML config and its --set overrides. The input is YAML text, then
// optionally a line "%%set" followed by one key.sub=value assignment per line.
// Expected: a Config, or vc3d::tools::ConfigError (the one error type the tools report for it).
#include <sstream>
#include <string>

#include "config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto split = text.find("\n%%set\n");
  const std::string yaml = text.substr(0, split);
  try {
    auto config = vc3d::tools::Config::from_string(yaml, "fuzz");
    if (split != std::string::npos) {
      std::istringstream lines(text.substr(split + 7));
      for (std::string line; std::getline(lines, line);) config.set(line);
    }
    // The reads a tool does: typed values with and without fallbacks, sections, then the checks.
    (void)config.get<int>("sampler.n_pts_per_ray", 64);
    (void)config.get<double>("training.lr", 1e-3);
    (void)config.get<std::string>("implicit_function.type", "grid");
    (void)config.get<std::vector<double>>("data.background", std::vector<double>{0, 0, 0});
    (void)config.get<bool>("renderer.white_background", false);
    if (config.has("a.b")) (void)config.get<long long>("a.b");
    (void)config.to_yaml();
    config.check_all_used();
  } catch (const vc3d::tools::ConfigError&) {
  }
  return 0;
}
