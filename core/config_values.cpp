// ConfigNode's typed reads: scalars as numbers, integers, booleans and
// strings (each echoed and recorded), lists of numbers, matrices, and the
// check of a map's keys against the allowed ones.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "core/config.hpp"

namespace fmc {
namespace {

template <typename T>
const char* expectation();
template <>
const char* expectation<double>() {
  return "a number";
}
template <>
const char* expectation<int>() {
  return "an integer";
}
template <>
const char* expectation<bool>() {
  return "true or false";
}
template <>
const char* expectation<std::string>() {
  return "a string";
}

}  // namespace

template <typename T>
T ConfigNode::as() const {
  if (!node_.IsScalar())
    fail(std::string("expected ") + expectation<T>() + ", got a " +
         (node_.IsMap()        ? "map"
          : node_.IsSequence() ? "list"
                               : "null"));
  try {
    const T value = node_.as<T>();
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(value)) fail("expected a finite number, got '" + node_.Scalar() + "'");
    }
    echo(node_.Scalar());
    return value;
  } catch (const YAML::BadConversion&) {
    fail(std::string("expected ") + expectation<T>() + ", got '" + node_.Scalar() + "'");
  }
}

template double ConfigNode::as<double>() const;
template int ConfigNode::as<int>() const;
template bool ConfigNode::as<bool>() const;
template std::string ConfigNode::as<std::string>() const;

std::vector<double> ConfigNode::as_numbers(int expected_size) const {
  const auto items = elements();
  if (expected_size >= 0 && static_cast<int>(items.size()) != expected_size) {
    fail("expected a list of " + std::to_string(expected_size) + " numbers, got " +
         std::to_string(items.size()));
  }
  std::vector<double> out;
  out.reserve(items.size());
  for (const auto& item : items) out.push_back(item.as<double>());
  return out;
}

Eigen::MatrixXd ConfigNode::as_matrix(int rows, int cols) const {
  const auto row_nodes = elements();
  if (static_cast<int>(row_nodes.size()) != rows) {
    fail("expected a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix (list of " +
         std::to_string(rows) + " rows), got " + std::to_string(row_nodes.size()) + " rows");
  }
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const auto values = row_nodes[r].as_numbers(cols);
    for (int c = 0; c < cols; ++c) m(r, c) = values[c];
  }
  return m;
}

void ConfigNode::expect_keys(const std::vector<std::string>& allowed) const {
  expect_map();
  for (const auto& item : node_) {
    const std::string key = item.first.as<std::string>();
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    const ConfigNode child = child_node(item.first, child_path(key));
    const std::string suggestion = nearest_key(key, allowed);
    std::string message = "unknown key '" + key + "'";
    if (!suggestion.empty()) message += "; did you mean '" + suggestion + "'?";
    std::string valid;
    for (const auto& a : allowed) valid += (valid.empty() ? "" : ", ") + a;
    message += " (valid keys: " + valid + ")";
    child.fail(message);
  }
}

}  // namespace fmc
