// Line-by-line reading of delimited text (CSV, whitespace-separated), skipping
// blank and '#' lines, with errors that name the file and the line.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "core/time.hpp"

namespace fmc {

class DelimitedFile {
 public:
  // separator ' ' splits on any whitespace; others split on that character.
  DelimitedFile(const std::string& path, char separator);

  // Advances to the next data line; false at the end of the file.
  bool next();
  int line() const { return line_; }
  const std::string& path() const { return path_; }
  const std::vector<std::string>& fields() const { return fields_; }
  std::size_t size() const { return fields_.size(); }

  // Field i as a finite number; `what` names it in errors.
  double number(std::size_t i, const char* what) const;
  TimeNs nanoseconds(std::size_t i) const;  // integer nanoseconds
  TimeNs seconds(std::size_t i) const;      // decimal seconds, exact
  // Fails unless the line has at least `count` fields (`layout` describes them).
  void expect_at_least(std::size_t count, const std::string& layout) const;

  // Throws InputError "path:line: message".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string path_;
  char separator_;
  std::ifstream in_;
  int line_ = 0;
  std::vector<std::string> fields_;
};

}  // namespace fmc
