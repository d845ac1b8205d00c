// Time is int64 nanoseconds everywhere inside fmc-svil.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

namespace fmc {

using TimeNs = std::int64_t;

constexpr TimeNs kNanosecondsPerSecond = 1'000'000'000;

inline TimeNs seconds_to_ns(double seconds) { return std::llround(seconds * 1e9); }
inline double ns_to_seconds(TimeNs t) { return static_cast<double>(t) * 1e-9; }

// Parses a decimal number of seconds ("1305031102.175304", "-0.5", "12") into
// nanoseconds exactly, without a detour through double (which would lose
// sub-microsecond digits on Unix-epoch stamps). Digits past the ninth decimal
// are rounded. Returns nullopt on anything that is not a plain decimal.
std::optional<TimeNs> parse_seconds(const std::string& text);

// Parses an integer number of nanoseconds (EuRoC stamps).
std::optional<TimeNs> parse_nanoseconds(const std::string& text);

// Formats nanoseconds as seconds with nine decimals ("12.000000001").
std::string format_seconds(TimeNs t);

}  // namespace fmc
