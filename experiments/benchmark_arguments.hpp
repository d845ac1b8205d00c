// Positional arguments of the benchmark programs: `--help` prints the usage,
// a value that is not a number (or out of range) is a one-line error naming
// the argument, instead of atoi's silent 0.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace fmc::bench {

// True (after printing `usage`) when any argument asks for help.
inline bool help_requested(int argc, char** argv, const char* usage) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", usage);
      return true;
    }
  }
  return false;
}

// argv[index] as a number in [min, max], or `fallback` when not given.
inline double number_argument(int argc, char** argv, int index, const char* name, double fallback,
                              double min, double max) {
  if (index >= argc) return fallback;
  const std::string text = argv[index];
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !(value >= min && value <= max)) {
    char range[64];
    std::snprintf(range, sizeof range, "[%g, %g]", min, max);
    throw std::invalid_argument("argument " + std::to_string(index) + " (" + name + "): '" + text +
                                "' is not a number in " + range + " (--help for the usage)");
  }
  return value;
}

inline int integer_argument(int argc, char** argv, int index, const char* name, int fallback,
                            int min, int max) {
  const double value = number_argument(argc, argv, index, name, fallback, min, max);
  if (value != static_cast<int>(value))
    throw std::invalid_argument("argument " + std::to_string(index) + " (" + name + "): '" +
                                argv[index] + "' is not a whole number");
  return static_cast<int>(value);
}

// The label of a table row for the distances [lo, hi) in metres, the last
// row open-ended ("beyond lo m").
inline std::string distance_label(double lo, double hi, bool last) {
  char label[32];
  if (last) {
    std::snprintf(label, sizeof label, "beyond %.0f m", lo);
  } else {
    std::snprintf(label, sizeof label, "%.0f-%.0f m", lo, hi);
  }
  return label;
}

}  // namespace fmc::bench
