#pragma once
// A YAML config (the course's Hydra-style files) with access tracking, so a tool can refuse keys
// it does not know: every key read is recorded, and check_all_used() throws on any other key.

#include <filesystem>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace vc3d::tools {

/// A config value that is missing, of the wrong type, or outside its range.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Config {
 public:
  Config() = default;
  explicit Config(YAML::Node root, std::string source = "config");

  /// Parses YAML text; `source` names it in error messages. Throws ConfigError.
  static Config from_string(const std::string& text, const std::string& source = "config");
  /// Reads a YAML file. Throws ConfigError when it is missing or malformed.
  static Config from_file(const std::filesystem::path& path);

  /// Applies one override "a.b.c=value"; value is parsed as YAML (numbers, lists, strings).
  void set(const std::string& assignment);

  /// True when the dotted key exists (marks it as used).
  bool has(const std::string& key) const;

  /// The value at `key`; throws ConfigError when missing or not convertible to T.
  template <typename T>
  T get(const std::string& key) const {
    const YAML::Node node = find(key);
    if (!node) throw ConfigError(source_ + ": missing key '" + key + "'");
    return convert<T>(node, key);
  }

  /// The value at `key`, or `fallback` (recorded in the resolved config) when missing.
  template <typename T>
  T get(const std::string& key, const T& fallback) {
    const YAML::Node node = find(key);
    if (!node) {
      insert(key, YAML::Node(fallback));
      used_.insert(key);
      return fallback;
    }
    return convert<T>(node, key);
  }

  /// Throws ConfigError naming the first key that was never read (a typo or an unknown option).
  void check_all_used() const;

  /// The whole tree as YAML text (defaults that were read included).
  std::string to_yaml() const;

  const std::string& source() const { return source_; }

 private:
  YAML::Node find(const std::string& key) const;
  void insert(const std::string& key, const YAML::Node& value);
  template <typename T>
  T convert(const YAML::Node& node, const std::string& key) const {
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(source_ + ": key '" + key + "' has a value of the wrong type ('" +
                        YAML::Dump(node) + "')");
    }
  }

  YAML::Node root_;
  std::string source_ = "config";
  mutable std::set<std::string> used_;
};

}  // namespace vc3d::tools
