// A string as a JSON string literal: quotes, backslashes and control
// characters escaped (the outputs' hand-written JSON: metrics.json, bag info).
#pragma once

#include <cstdio>
#include <string>

namespace fmc {

inline std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
      out += buffer;
      continue;
    }
    out += c;
  }
  return out + "\"";
}

}  // namespace fmc
