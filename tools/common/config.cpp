#include "config.h"

#include <fstream>
#include <sstream>

namespace vc3d::tools {
namespace {

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream stream(key);
  std::string part;
  while (std::getline(stream, part, '.')) {
    if (part.empty()) throw ConfigError("malformed config key '" + key + "'");
    parts.push_back(part);
  }
  if (parts.empty()) throw ConfigError("empty config key");
  return parts;
}

// Descends without creating nodes (const access never inserts in yaml-cpp).
YAML::Node descend(const YAML::Node& node, const std::vector<std::string>& parts, std::size_t i) {
  if (i == parts.size()) return node;
  if (!node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  const YAML::Node child = node[parts[i]];
  if (!child) return YAML::Node(YAML::NodeType::Undefined);
  return descend(child, parts, i + 1);
}

bool covered(const std::string& path, const std::set<std::string>& used) {
  for (std::string p = path;;) {
    if (used.count(p)) return true;
    const auto dot = p.rfind('.');
    if (dot == std::string::npos) return false;
    p.resize(dot);
  }
}

void first_unused(const YAML::Node& node, const std::string& path, const std::set<std::string>& used,
                  std::string& out) {
  if (!out.empty()) return;
  if (node.IsMap() && node.size() > 0) {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      first_unused(kv.second, path.empty() ? key : path + "." + key, used, out);
    }
    return;
  }
  if (!path.empty() && !covered(path, used)) out = path;
}

}  // namespace

Config::Config(YAML::Node root, std::string source) : root_(root), source_(std::move(source)) {
  if (!root_ || root_.IsNull()) root_ = YAML::Node(YAML::NodeType::Map);
  if (!root_.IsMap()) throw ConfigError(source_ + ": expected a mapping of keys at the top level");
}

Config Config::from_string(const std::string& text, const std::string& source) {
  try {
    return Config(YAML::Load(text), source);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": malformed YAML: " + e.what());
  }
}

Config Config::from_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("config file '" + path.string() + "' not found or unreadable");
  std::stringstream text;
  text << in.rdbuf();
  return from_string(text.str(), path.string());
}

void Config::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set expects key.sub=value, got '" + assignment + "'");
  }
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set " + key + ": malformed value: " + e.what());
  }
  insert(key, value);
}

bool Config::has(const std::string& key) const { return static_cast<bool>(find(key)); }

YAML::Node Config::find(const std::string& key) const {
  const YAML::Node node = descend(root_, split_key(key), 0);
  if (node) used_.insert(key);
  return node;
}

void Config::insert(const std::string& key, const YAML::Node& value) {
  const auto parts = split_key(key);
  YAML::Node current = root_;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node child = current[parts[i]];
    if (!child || child.IsNull()) {
      current[parts[i]] = YAML::Node(YAML::NodeType::Map);
      child = current[parts[i]];
    } else if (!child.IsMap()) {
      throw ConfigError(source_ + ": cannot set '" + key + "': '" + parts[i] + "' is not a section");
    }
    current.reset(child);  // rebind, not assign (assignment would overwrite the tree)
  }
  current[parts.back()] = value;
}

void Config::check_all_used() const {
  std::string unused;
  try {
    first_unused(root_, "", used_, unused);
  } catch (const YAML::Exception& e) {
    // A key that is not a plain name ("[2]: x", "{a: 1}: x"); found by fuzz_config.
    throw ConfigError(source_ + ": a key is not a plain name (" + e.what() + ")");
  }
  if (!unused.empty()) throw ConfigError(source_ + ": unknown key '" + unused + "'");
}

std::string Config::to_yaml() const {
  YAML::Emitter out;
  out << root_;
  return std::string(out.c_str()) + "\n";
}

}  // namespace vc3d::tools
