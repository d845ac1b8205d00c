// YAML configuration access with errors that name the file, the line, the
// key path and what was expected, e.g.
//   configs/pipelines/x.yaml:12: fusion.factors[1].weight.value: expected a number, got 'high'
// Unknown keys are rejected with the nearest valid key suggested.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace fmc {

// One `--set KEY=VALUE` of the command line: the value (YAML) replaces the
// one at KEY after the file (and what it extends) is loaded. KEY is a dotted
// path; a list element is chosen by [index], by [type] (the element whose
// `type` is that, e.g. fusion.factors[absolute_pose].weight.value) or by
// [key=value] (svio.window.factors[camera=left].loss.scale).
struct ConfigOverride {
  std::string key;
  std::string value;  // YAML text: 0.5, sunny, [5, 10], {policy: fixed, value: 0.9}, null

  // Parses "KEY=VALUE"; throws ConfigError naming the text.
  static ConfigOverride parse(const std::string& assignment);
  std::string text() const { return key + "=" + value; }
};

// Where each key path of a loaded config was written (file and line): a file
// laid over another by `extends:` or changed by `--set` is one merged tree
// whose nodes no longer carry their file's marks. Defined in config.cpp.
struct ConfigOrigins;

class ConfigNode {
 public:
  // Parses a file (a syntax error names the file, line and column) and
  // applies `overrides` in order; a key path that does not lead anywhere (a
  // missing list element, a scalar in the way) is an error naming the
  // override. New map keys are created, so a typo is reported by the
  // unknown-key check of whoever reads that section.
  static ConfigNode load_file(const std::string& path,
                              const std::vector<ConfigOverride>& overrides = {});
  // Parses text; `name` stands in for the file name in errors.
  static ConfigNode parse(const std::string& text, const std::string& name);

  ConfigNode(YAML::Node node, std::shared_ptr<const std::string> file, std::string path);

  const std::string& file() const { return *file_; }
  const std::string& path() const { return path_; }
  // Directory of the file, for resolving relative paths in it ("" if none).
  std::string directory() const;
  const YAML::Node& yaml() const { return node_; }

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return !node_.IsDefined() || node_.IsNull(); }
  bool has(const std::string& key) const;
  std::vector<std::string> keys() const;

  // Required child of a map.
  ConfigNode operator[](const std::string& key) const;
  std::optional<ConfigNode> find(const std::string& key) const;
  // Elements of a sequence.
  std::vector<ConfigNode> elements() const;

  // This node's scalar as T; a mismatch names the key and what was expected.
  template <typename T>
  T as() const;
  template <typename T>
  T get(const std::string& key) const {
    return (*this)[key].as<T>();
  }
  // The value at `key`, else `fallback` (which is recorded as the value used).
  template <typename T>
  T get_or(const std::string& key, const T& fallback) const {
    const auto child = find(key);
    if (child) return child->as<T>();
    note_default(key, scalar_text(fallback));
    return fallback;
  }
  // A sequence of numbers; `expected_size` < 0 accepts any length.
  std::vector<double> as_numbers(int expected_size = -1) const;
  // A rows x cols matrix written as a list of rows ([[..], [..]]).
  Eigen::MatrixXd as_matrix(int rows, int cols) const;

  // Rejects any key not in `allowed`, suggesting the nearest allowed one.
  void expect_keys(const std::vector<std::string>& allowed) const;
  // Fails unless the node is a map.
  void expect_map() const;

  // Throws ConfigError "file:line: path: message".
  [[noreturn]] void fail(const std::string& message) const;
  std::string location() const;

 private:
  std::string child_path(const std::string& key) const;
  // A child node at `path`, knowing the origins this node knows.
  ConfigNode child_node(YAML::Node node, std::string path) const;
  void echo(const std::string& value) const;
  void note_default(const std::string& key, const std::string& value) const;
  static std::string scalar_text(double v);
  static std::string scalar_text(int v) { return std::to_string(v); }
  static std::string scalar_text(bool v) { return v ? "true" : "false"; }
  static std::string scalar_text(const std::string& v) { return v; }

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
  std::shared_ptr<const ConfigOrigins> origins_;  // set by load_file
};

// With verbose on, every scalar value read from any config is printed once to
// stderr as "[config] file: key.path = value".
void set_config_echo(bool verbose);

// Every value read so far from config `file` (parsed as load_file or parse
// named it), defaults supplied by get_or included, as a YAML tree in the
// file's own layout: what a run actually used (config.resolved.yaml).
YAML::Node config_values_read(const std::string& file);
// The files config_values_read knows, in name order.
std::vector<std::string> config_files_read();

// The candidate closest to `key` by edit distance (empty if none is close).
std::string nearest_key(const std::string& key, const std::vector<std::string>& candidates);

// Resolves `path` relative to `base_directory` unless it is absolute.
std::string resolve_path(const std::string& base_directory, const std::string& path);

}  // namespace fmc
