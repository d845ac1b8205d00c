// A named registry: type name -> entry (a one-line description, the config
// keys it accepts, and a value such as a creator). Looking up an unknown name
// is an error that lists the valid names.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/config.hpp"
#include "core/error.hpp"

namespace fmc {

struct ConfigKeyDoc {
  std::string key;
  std::string description;
};

template <typename Value>
class Registry {
 public:
  struct Entry {
    std::string name;
    std::string description;
    std::vector<ConfigKeyDoc> keys;
    Value value;
  };

  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

  const std::string& kind() const { return kind_; }

  void add(Entry entry) {
    if (entries_.count(entry.name) != 0) {
      throw Error(kind_ + " '" + entry.name + "' is registered twice");
    }
    std::string name = entry.name;
    entries_.emplace(std::move(name), std::move(entry));
  }

  bool contains(const std::string& name) const { return entries_.count(name) != 0; }

  // The entry for `name`; `where` (optional) locates the error in a config.
  const Entry& at(const std::string& name, const ConfigNode* where = nullptr) const {
    const auto it = entries_.find(name);
    if (it != entries_.end()) return it->second;
    std::string message = "unknown " + kind_ + " '" + name + "'";
    const std::string suggestion = nearest_key(name, names());
    if (!suggestion.empty()) message += "; did you mean '" + suggestion + "'?";
    message += " (valid: " + joined_names() + ")";
    if (where != nullptr) where->fail(message);
    throw ConfigError(message);
  }

  // Entry named by node["type"], after checking node's keys against the
  // entry's documented keys (plus "type").
  const Entry& at_config(const ConfigNode& node) const {
    node.expect_map();
    const ConfigNode type = node["type"];
    const Entry& entry = at(type.as<std::string>(), &type);
    std::vector<std::string> allowed = {"type"};
    for (const auto& k : entry.keys) allowed.push_back(k.key);
    node.expect_keys(allowed);
    return entry;
  }

  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [name, entry] : entries_) out.push_back(name);
    return out;
  }

  std::string joined_names() const {
    std::string out;
    for (const auto& [name, entry] : entries_) out += (out.empty() ? "" : ", ") + name;
    return out;
  }

  const std::map<std::string, Entry>& entries() const { return entries_; }

 private:
  std::string kind_;
  std::map<std::string, Entry> entries_;
};

}  // namespace fmc
