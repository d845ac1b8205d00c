#include "core/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

namespace fmc {
namespace {

bool g_echo = false;
std::mutex g_echo_mutex;
std::set<std::string> g_echoed;
// file -> key path -> value, for config_values_read.
std::map<std::string, std::map<std::string, std::string>> g_values_read;

void record_value(const std::string& file, const std::string& path, const std::string& value) {
  const std::lock_guard<std::mutex> lock(g_echo_mutex);
  g_values_read[file].emplace(path, value);
}

// "a.b[2].c" -> {"a", "b", "[2]", "c"}.
std::vector<std::string> path_segments(const std::string& path) {
  std::vector<std::string> out;
  std::string current;
  for (const char c : path) {
    if (c == '.' || c == '[') {
      if (!current.empty()) out.push_back(current);
      current = c == '[' ? "[" : "";
    } else if (c == ']') {
      out.push_back(current + "]");
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) out.push_back(current);
  return out;
}

void insert_value(YAML::Node node, const std::vector<std::string>& segments, std::size_t i,
                  const std::string& value) {
  if (i == segments.size()) return;
  const std::string& s = segments[i];
  YAML::Node child;
  if (s.front() == '[') {
    const auto index = static_cast<std::size_t>(std::stoul(s.substr(1, s.size() - 2)));
    while (node.size() <= index) node.push_back(YAML::Node());
    child = node[index];
  } else {
    child = node[s];
  }
  if (i + 1 == segments.size()) {
    child = value;
  } else {
    insert_value(child, segments, i + 1, value);
  }
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

bool file_exists_for_config(const std::string& path) { return std::ifstream(path).good(); }

}  // namespace

void set_config_echo(bool verbose) { g_echo = verbose; }

std::string nearest_key(const std::string& key, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(3, key.size() / 2) + 1;
  for (const auto& candidate : candidates) {
    const std::size_t d = edit_distance(key, candidate);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  return best;
}

std::string resolve_path(const std::string& base_directory, const std::string& path) {
  if (path.empty() || path.front() == '/' || base_directory.empty()) return path;
  return base_directory + "/" + path;
}

namespace {

// `over` laid on `base`: maps merge key by key, anything else replaces.
YAML::Node merged(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (const auto& entry : over) {
    const std::string key = entry.first.as<std::string>();
    out[key] = out[key] ? merged(out[key], entry.second) : YAML::Clone(entry.second);
  }
  return out;
}

std::string joined_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

// YAML keeps both of two equal keys in a map and a lookup finds the first:
// the value the user wrote last would be ignored without a word.
// The message for a map key at `path` that is a list, a map or null.
std::string key_not_a_name(const std::string& path) {
  return (path.empty() ? std::string("(top level)") : path) +
         ": a map key must be a name, not a list, a map or null";
}

void reject_duplicate_keys(const YAML::Node& node, const std::string& name,
                           const std::string& path) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& item : node) {
      if (!item.first.IsScalar())
        throw ConfigError(name + ":" + std::to_string(item.first.Mark().line + 1) + ": " +
                          key_not_a_name(path));
      const std::string key = item.first.Scalar();
      if (!seen.insert(key).second)
        throw ConfigError(name + ":" + std::to_string(item.first.Mark().line + 1) + ": " +
                          joined_path(path, key) + ": key given twice in the same map");
      reject_duplicate_keys(item.second, name, joined_path(path, key));
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      reject_duplicate_keys(node[i], name, path + "[" + std::to_string(i) + "]");
  }
}

}  // namespace

struct ConfigOrigins {
  struct Origin {
    std::shared_ptr<const std::string> file;
    int line = 0;  // 1-based; 0: none (a --set value)
  };
  std::map<std::string, Origin> at;  // by key path, as ConfigNode names paths

  // Every path of `node` (at `path`; `line` where its mark has none), as the
  // node's own mark names it in a file read alone (a block map's first key).
  // `marked` false: the node's marks are not lines of `file` (a --set value).
  void record(const YAML::Node& node, const std::string& path,
              const std::shared_ptr<const std::string>& file, int line, bool marked = true) {
    const auto line_of = [&](const YAML::Mark& mark, int otherwise) {
      return marked && mark.line >= 0 ? mark.line + 1 : otherwise;
    };
    at[path] = Origin{file, line_of(node.Mark(), line)};
    if (node.IsMap()) {
      for (const auto& entry : node) {
        // Keys are names (ConfigNode::parse refuses others); a --set value's
        // map keys are checked here.
        if (!entry.first.IsScalar()) throw ConfigError(*file + ": " + key_not_a_name(path));
        record(entry.second, joined_path(path, entry.first.Scalar()), file,
               line_of(entry.first.Mark(), line), marked);
      }
    } else if (node.IsSequence()) {
      for (std::size_t i = 0; i < node.size(); ++i)
        record(node[i], path + "[" + std::to_string(i) + "]", file, line, marked);
    }
  }
  // Forgets `path` and everything below it (a value that was replaced).
  void forget(const std::string& path) {
    for (auto it = at.lower_bound(path);
         it != at.end() && it->first.compare(0, path.size(), path) == 0;) {
      const std::string& key = it->first;
      const bool below =
          key.size() == path.size() || key[path.size()] == '.' || key[path.size()] == '[';
      it = below ? at.erase(it) : std::next(it);
    }
  }
  // The origins of `over` laid on `base` at `path`, as merged() lays them.
  void overlay(const YAML::Node& base, const YAML::Node& over, const std::string& path,
               const std::shared_ptr<const std::string>& file) {
    for (const auto& entry : over) {
      const std::string key = entry.first.as<std::string>();
      const std::string child = joined_path(path, key);
      const YAML::Node below = base.IsMap() ? base[key] : YAML::Node();
      if (below && below.IsMap() && entry.second.IsMap()) {
        at[child] = Origin{file, entry.second.Mark().line + 1};
        overlay(below, entry.second, child, file);
      } else {
        forget(child);
        record(entry.second, child, file, entry.first.Mark().line + 1);
      }
    }
  }
};

namespace {

YAML::Node load_with_extends(const std::string& path, int depth, ConfigOrigins& origins) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  YAML::Node root = ConfigNode::parse(buffer.str(), path).yaml();
  const auto file = std::make_shared<const std::string>(path);
  if (!root.IsMap() || !root["extends"]) {
    origins.record(root, "", file, 0);
    return root;
  }
  const ConfigNode file_root(root, file, "");
  const ConfigNode extends = file_root["extends"];
  if (depth >= 8) extends.fail("extends nests deeper than 8 files (a cycle?)");
  const std::string base_path = resolve_path(file_root.directory(), extends.as<std::string>());
  if (!file_exists_for_config(base_path)) extends.fail("no such file: " + base_path);
  const YAML::Node base = load_with_extends(base_path, depth + 1, origins);
  root.remove("extends");
  origins.overlay(base, root, "", file);
  return merged(base, root);
}

std::string trimmed(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t") - begin + 1);
}

// The index of the element of `list` that `selector` (the text inside [..]) names.
std::size_t select_element(const YAML::Node& list, const std::string& selector,
                           const std::string& where) {
  if (!list.IsSequence())
    throw ConfigError(where + ": not a list, cannot select [" + selector + "]");
  if (!selector.empty() && std::all_of(selector.begin(), selector.end(), ::isdigit)) {
    // Past nine digits no list is that long (and stoul would overflow).
    const std::size_t index = selector.size() <= 9 ? std::stoul(selector) : list.size();
    if (index >= list.size()) {
      throw ConfigError(where + ": no element [" + selector + "] (the list has " +
                        std::to_string(list.size()) + ")");
    }
    return index;
  }
  const auto equals = selector.find('=');
  const std::string key =
      equals == std::string::npos ? "type" : trimmed(selector.substr(0, equals));
  const std::string value =
      equals == std::string::npos ? selector : trimmed(selector.substr(equals + 1));
  std::vector<std::size_t> matches;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node element = list[i];
    if (element.IsMap() && element[key] && element[key].IsScalar() &&
        element[key].Scalar() == value)
      matches.push_back(i);
  }
  if (matches.empty()) throw ConfigError(where + ": no element with " + key + " '" + value + "'");
  if (matches.size() > 1) {
    throw ConfigError(where + ": " + std::to_string(matches.size()) + " elements have " + key +
                      " '" + value + "'; choose one by [index] or [key=value]");
  }
  return matches.front();
}

void apply_override(YAML::Node& root, const ConfigOverride& o, const std::string& file,
                    ConfigOrigins& origins) {
  const std::string where = file + ": --set " + o.key;
  YAML::Node value;
  try {
    value = YAML::Load(o.value);
  } catch (const YAML::Exception& e) {
    throw ConfigError(where + ": malformed YAML value '" + o.value + "': " + e.msg);
  }
  // Split "a.b[sel].c" into names and selectors, keeping '=' and '.' inside [..].
  std::vector<std::pair<bool, std::string>> steps;  // (is selector, text)
  std::string current;
  for (std::size_t i = 0; i < o.key.size(); ++i) {
    const char c = o.key[i];
    if (c == '[') {
      const auto close = o.key.find(']', i);
      if (close == std::string::npos) throw ConfigError(where + ": unclosed '['");
      if (!current.empty()) steps.emplace_back(false, current);
      current.clear();
      steps.emplace_back(true, trimmed(o.key.substr(i + 1, close - i - 1)));
      i = close;
    } else if (c == '.') {
      if (!current.empty()) steps.emplace_back(false, current);
      current.clear();
    } else {
      current += c;
    }
  }
  if (!current.empty()) steps.emplace_back(false, current);
  if (steps.empty()) throw ConfigError(where + ": empty key");
  if (!root.IsMap()) root = YAML::Node(YAML::NodeType::Map);
  YAML::Node node = root;
  std::string walked;
  std::string path;  // as ConfigNode names it: list elements by index
  const auto source = std::make_shared<const std::string>("--set " + o.text());
  const auto record = [&] {
    origins.forget(path);
    origins.record(value, path, source, 0, false);
  };
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& [is_selector, text] = steps[i];
    const bool last = i + 1 == steps.size();
    if (is_selector) {
      const std::size_t index = select_element(node, text, file + ": --set " + walked);
      YAML::Node element = node[index];
      walked += "[" + text + "]";
      path += "[" + std::to_string(index) + "]";
      if (last) {
        element = value;
        record();
        return;
      }
      node.reset(element);
      continue;
    }
    walked += (walked.empty() ? "" : ".") + text;
    path = joined_path(path, text);
    if (node.IsNull() || !node.IsDefined()) node = YAML::Node(YAML::NodeType::Map);
    if (!node.IsMap())
      throw ConfigError(file + ": --set " + walked + ": the value above '" + text +
                        "' is not a map");
    if (last) {
      node[text] = value;
      record();
      return;
    }
    YAML::Node child = node[text];
    if (!child.IsDefined() || child.IsNull()) {
      node[text] = YAML::Node(YAML::NodeType::Map);
      child.reset(node[text]);
    }
    node.reset(child);
  }
}

}  // namespace

ConfigOverride ConfigOverride::parse(const std::string& assignment) {
  // The first '=' outside [..] splits key and value.
  int depth = 0;
  for (std::size_t i = 0; i < assignment.size(); ++i) {
    const char c = assignment[i];
    if (c == '[') ++depth;
    if (c == ']') --depth;
    if (c == '=' && depth == 0) {
      ConfigOverride o{trimmed(assignment.substr(0, i)), trimmed(assignment.substr(i + 1))};
      if (o.key.empty()) break;
      if (o.value.empty())
        throw ConfigError("--set '" + assignment +
                          "': no value after '=' (KEY=VALUE; null for an empty value)");
      return o;
    }
  }
  throw ConfigError("--set '" + assignment +
                    "': expected KEY=VALUE, e.g. svio.window.keyframes=15");
}

ConfigNode ConfigNode::load_file(const std::string& path,
                                 const std::vector<ConfigOverride>& overrides) {
  // A root `extends: FILE` (relative to this file) lays this file over FILE;
  // errors name the file and line each value came from (or its --set), and
  // relative paths resolve against this file's directory.
  auto origins = std::make_shared<ConfigOrigins>();
  YAML::Node root = load_with_extends(path, 0, *origins);
  for (const ConfigOverride& o : overrides) apply_override(root, o, path, *origins);
  const auto file = std::make_shared<const std::string>(path);
  origins->at[""] = ConfigOrigins::Origin{file, 0};
  ConfigNode node(root, file, "");
  node.origins_ = std::move(origins);
  return node;
}

ConfigNode ConfigNode::parse(const std::string& text, const std::string& name) {
  try {
    const YAML::Node root = YAML::Load(text);
    reject_duplicate_keys(root, name, "");
    return ConfigNode(root, std::make_shared<const std::string>(name), "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": malformed YAML: " + e.msg);
  }
}

ConfigNode::ConfigNode(YAML::Node node, std::shared_ptr<const std::string> file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

std::string ConfigNode::directory() const {
  const auto slash = file_->rfind('/');
  return slash == std::string::npos ? std::string(".") : file_->substr(0, slash);
}

std::string ConfigNode::location() const {
  const std::string what = path_.empty() ? std::string("(top level)") : path_;
  if (origins_) {
    const auto origin = origins_->at.find(path_);
    if (origin != origins_->at.end()) {
      const auto& [file, line] = origin->second;
      return *file + (line > 0 ? ":" + std::to_string(line) : "") + ": " + what;
    }
  }
  std::string where = *file_;
  if (node_.IsDefined() && node_.Mark().line >= 0)
    where += ":" + std::to_string(node_.Mark().line + 1);
  return where + ": " + what;
}

ConfigNode ConfigNode::child_node(YAML::Node node, std::string path) const {
  ConfigNode child(std::move(node), file_, std::move(path));
  child.origins_ = origins_;
  return child;
}

void ConfigNode::fail(const std::string& message) const {
  throw ConfigError(location() + ": " + message);
}

std::string ConfigNode::child_path(const std::string& key) const { return joined_path(path_, key); }

void ConfigNode::expect_map() const {
  if (!node_.IsMap()) fail("expected a map of keys");
}

bool ConfigNode::has(const std::string& key) const {
  return node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  if (!node_.IsMap()) return out;
  for (const auto& item : node_) out.push_back(item.first.as<std::string>());
  return out;
}

ConfigNode ConfigNode::operator[](const std::string& key) const {
  expect_map();
  const YAML::Node child = node_[key];
  if (!child.IsDefined() || child.IsNull()) fail("missing required key '" + key + "'");
  return child_node(child, child_path(key));
}

std::optional<ConfigNode> ConfigNode::find(const std::string& key) const {
  if (!node_.IsDefined() || node_.IsNull()) return std::nullopt;
  expect_map();
  const YAML::Node child = node_[key];
  if (!child.IsDefined() || child.IsNull()) return std::nullopt;
  return child_node(child, child_path(key));
}

std::vector<ConfigNode> ConfigNode::elements() const {
  if (!node_.IsSequence()) fail("expected a list");
  std::vector<ConfigNode> out;
  for (std::size_t i = 0; i < node_.size(); ++i) {
    out.push_back(child_node(node_[i], path_ + "[" + std::to_string(i) + "]"));
  }
  return out;
}

std::string ConfigNode::scalar_text(double v) {
  std::ostringstream out;
  out.precision(15);
  out << v;
  return out.str();
}

void ConfigNode::note_default(const std::string& key, const std::string& value) const {
  record_value(*file_, child_path(key), value);
  if (g_echo) ConfigNode(YAML::Node(), file_, child_path(key)).echo(value + " (default)");
}

std::vector<std::string> config_files_read() {
  const std::lock_guard<std::mutex> lock(g_echo_mutex);
  std::vector<std::string> files;
  for (const auto& entry : g_values_read) files.push_back(entry.first);
  return files;
}

YAML::Node config_values_read(const std::string& file) {
  std::map<std::string, std::string> values;
  {
    const std::lock_guard<std::mutex> lock(g_echo_mutex);
    const auto it = g_values_read.find(file);
    if (it != g_values_read.end()) values = it->second;
  }
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& [path, value] : values) insert_value(root, path_segments(path), 0, value);
  return root;
}

void ConfigNode::echo(const std::string& value) const {
  record_value(*file_, path_, value);
  if (!g_echo) return;
  const std::lock_guard<std::mutex> lock(g_echo_mutex);
  const std::string line = *file_ + ": " + path_ + " = " + value;
  if (g_echoed.insert(line).second) std::fprintf(stderr, "[config] %s\n", line.c_str());
}

}  // namespace fmc
