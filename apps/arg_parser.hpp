// A small command-line parser for the fmc-svil subcommands: positionals,
// --options with values, flags, and generated --help text.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/error.hpp"

namespace fmc {

class UsageError : public Error {
 public:
  using Error::Error;
};

// `text` as one shell word (single-quoted when it holds anything special).
std::string shell_quoted(const std::string& text);

class ArgParser {
 public:
  ArgParser(std::string command, std::string summary);

  void positional(const std::string& name, const std::string& help);
  void option(const std::string& name, const std::string& value_name, const std::string& help,
              std::optional<std::string> default_value = std::nullopt, bool required = false);
  void flag(const std::string& name, const std::string& help);
  // An option that may be given several times (--set a=1 --set b=2).
  void repeated_option(const std::string& name, const std::string& value_name,
                       const std::string& help);
  void epilog(const std::string& text) { epilog_ = text; }

  // False when --help was asked for (help printed); throws UsageError.
  bool parse(int argc, const char* const* argv);

  std::string get(const std::string& name) const;
  std::optional<std::string> find(const std::string& name) const;
  bool flag_set(const std::string& name) const;
  // Every value of a repeated option, in command-line order.
  std::vector<std::string> get_all(const std::string& name) const;
  double get_double(const std::string& name) const;
  int get_int(const std::string& name) const;

  std::string help() const;

 private:
  struct Spec {
    std::string name, value_name, help;
    std::optional<std::string> default_value;
    bool required = false;
    bool is_flag = false;
    bool repeated = false;
  };
  std::string command_, summary_, epilog_;
  std::vector<Spec> positionals_;
  std::vector<Spec> options_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> repeated_values_;
};

}  // namespace fmc
