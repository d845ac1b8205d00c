#include "apps/arg_parser.hpp"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace fmc {

std::string shell_quoted(const std::string& text) {
  const bool plain = !text.empty() && text.find_first_not_of(
                                          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                          "0123456789_./=:,+-@%") == std::string::npos;
  if (plain) return text;
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

ArgParser::ArgParser(std::string command, std::string summary)
    : command_(std::move(command)), summary_(std::move(summary)) {}

void ArgParser::positional(const std::string& name, const std::string& help) {
  positionals_.push_back({name, name, help, std::nullopt, true, false});
}

void ArgParser::option(const std::string& name, const std::string& value_name,
                       const std::string& help, std::optional<std::string> default_value,
                       bool required) {
  options_.push_back({name, value_name, help, std::move(default_value), required, false});
}

void ArgParser::flag(const std::string& name, const std::string& help) {
  options_.push_back({name, "", help, std::nullopt, false, true});
}

void ArgParser::repeated_option(const std::string& name, const std::string& value_name,
                                const std::string& help) {
  options_.push_back({name, value_name, help + " (repeatable)", std::nullopt, false, false, true});
}

bool ArgParser::parse(int argc, const char* const* argv) {
  std::size_t next_positional = 0;
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::printf("%s", help().c_str());
      return false;
    }
    if (arg.rfind("--", 0) == 0) {
      std::string name = arg.substr(2);
      std::optional<std::string> inline_value;
      if (const auto eq = name.find('='); eq != std::string::npos) {
        inline_value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      const Spec* spec = nullptr;
      for (const auto& o : options_) {
        if (o.name == name) spec = &o;
      }
      if (spec == nullptr) throw UsageError("unknown option '--" + name + "'");
      if (spec->is_flag) {
        if (inline_value) throw UsageError("flag '--" + name + "' takes no value");
        values_[name] = "1";
      } else {
        if (!inline_value && i + 1 >= argc)
          throw UsageError("option '--" + name + "' needs a value (" + spec->value_name + ")");
        const std::string value = inline_value ? *inline_value : std::string(argv[++i]);
        if (spec->repeated) repeated_values_[name].push_back(value);
        values_[name] = value;
      }
      continue;
    }
    if (next_positional >= positionals_.size())
      throw UsageError("unexpected argument '" + arg + "'");
    values_[positionals_[next_positional++].name] = arg;
  }
  if (next_positional < positionals_.size()) {
    throw UsageError("missing argument " + positionals_[next_positional].name);
  }
  for (const auto& o : options_) {
    if (values_.count(o.name) != 0) continue;
    if (o.required)
      throw UsageError("missing required option '--" + o.name + " " + o.value_name + "'");
    if (o.default_value) values_[o.name] = *o.default_value;
  }
  return true;
}

std::string ArgParser::get(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) throw UsageError("missing '" + name + "'");
  return it->second;
}

std::optional<std::string> ArgParser::find(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

bool ArgParser::flag_set(const std::string& name) const { return values_.count(name) != 0; }

std::vector<std::string> ArgParser::get_all(const std::string& name) const {
  const auto it = repeated_values_.find(name);
  return it == repeated_values_.end() ? std::vector<std::string>{} : it->second;
}

double ArgParser::get_double(const std::string& name) const {
  const std::string text = get(name);
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0')
    throw UsageError("--" + name + ": expected a number, got '" + text + "'");
  return value;
}

int ArgParser::get_int(const std::string& name) const {
  const std::string text = get(name);
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0')
    throw UsageError("--" + name + ": expected an integer, got '" + text + "'");
  return static_cast<int>(value);
}

std::string ArgParser::help() const {
  // The command's name: its leading lower-case words ("bag convert"); its
  // positionals and required options, if spelled in command_, come next.
  std::string name;
  std::istringstream words(command_);
  for (std::string w; words >> w && !w.empty() && std::islower(static_cast<unsigned char>(w[0]));)
    name += (name.empty() ? "" : " ") + w;
  std::string out = "usage: fmc-svil " + name;
  for (const auto& p : positionals_) out += " " + p.name;
  for (const auto& o : options_) {
    if (o.required) out += " --" + o.name + " " + o.value_name;
  }
  out += " [options]\n\n" + summary_ + "\n";
  if (!positionals_.empty()) {
    out += "\narguments:\n";
    for (const auto& p : positionals_) {
      char line[512];
      std::snprintf(line, sizeof(line), "  %-26s %s\n", p.name.c_str(), p.help.c_str());
      out += line;
    }
  }
  out += "\noptions:\n";
  for (const auto& o : options_) {
    const std::string left = "--" + o.name + (o.is_flag ? "" : " " + o.value_name);
    std::string right = o.help;
    if (o.default_value) right += " (default: " + *o.default_value + ")";
    if (o.required) right += " (required)";
    char line[1024];
    std::snprintf(line, sizeof(line), "  %-26s %s\n", left.c_str(), right.c_str());
    out += line;
  }
  out += "  --help                     show this help\n";
  if (!epilog_.empty()) out += "\n" + epilog_ + "\n";
  return out;
}

}  // namespace fmc
