// Exceptions that carry a one-line, user-facing message (file, key or line,
// and what was expected). The fmc-svil program prints them and exits non-zero.
#pragma once

#include <stdexcept>
#include <string>

namespace fmc {

// Base of every error fmc-svil reports to a user.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A configuration file is malformed, has an unknown or missing key, or a value
// of the wrong type.
class ConfigError : public Error {
 public:
  using Error::Error;
};

// A data file (trajectory, covariance sidecar, IMU log) has a bad line.
class InputError : public Error {
 public:
  using Error::Error;
};

}  // namespace fmc
