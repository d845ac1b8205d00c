#include "core/delimited_file.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "core/error.hpp"

namespace fmc {

DelimitedFile::DelimitedFile(const std::string& path, char separator)
    : path_(path), separator_(separator), in_(path) {
  if (!in_) throw InputError(path + ": cannot open file");
  std::error_code ignored;
  if (std::filesystem::is_directory(path, ignored))
    throw InputError(path + ": is a directory, not a file");
}

bool DelimitedFile::next() {
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    // Blank is what the whitespace split skips too (a form feed alone is
    // blank, not a line of no fields).
    const auto first = text.find_first_not_of(" \t\r\f\v\n");
    if (first == std::string::npos || text[first] == '#') continue;
    fields_.clear();
    std::istringstream stream(text);
    std::string token;
    if (separator_ == ' ') {
      while (stream >> token) fields_.push_back(token);
    } else {
      while (std::getline(stream, token, separator_)) {
        const auto begin = token.find_first_not_of(" \t\r");
        const auto end = token.find_last_not_of(" \t\r");
        fields_.push_back(begin == std::string::npos ? "" : token.substr(begin, end - begin + 1));
      }
    }
    return true;
  }
  return false;
}

void DelimitedFile::fail(const std::string& message) const {
  throw InputError(path_ + ":" + std::to_string(line_) + ": " + message);
}

void DelimitedFile::expect_at_least(std::size_t count, const std::string& layout) const {
  if (fields_.size() < count) {
    fail("expected " + std::to_string(count) + " values '" + layout + "', got " +
         std::to_string(fields_.size()));
  }
}

double DelimitedFile::number(std::size_t i, const char* what) const {
  const std::string& token = fields_.at(i);
  char* end = nullptr;
  const double value = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size()) {
    fail(std::string("expected a number for ") + what + ", got '" + token + "'");
  }
  if (!std::isfinite(value)) fail(std::string("non-finite value for ") + what);
  return value;
}

TimeNs DelimitedFile::nanoseconds(std::size_t i) const {
  const auto t = parse_nanoseconds(fields_.at(i));
  if (!t) fail("expected an integer timestamp in nanoseconds, got '" + fields_.at(i) + "'");
  return *t;
}

TimeNs DelimitedFile::seconds(std::size_t i) const {
  const auto t = parse_seconds(fields_.at(i));
  if (!t) fail("expected a timestamp in seconds, got '" + fields_.at(i) + "'");
  return *t;
}

}  // namespace fmc
