#include "core/time.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace fmc {

namespace {
// The most whole seconds whose nanoseconds, with nine decimals and a rounding
// unit added, stay within int64 (9223372036.854775807 s).
constexpr TimeNs kMaxWholeSeconds = 9'223'372'035LL;
}  // namespace

std::optional<TimeNs> parse_seconds(const std::string& text) {
  std::size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '-' || text[i] == '+')) {
    negative = text[i] == '-';
    ++i;
  }
  TimeNs whole = 0;
  std::size_t whole_digits = 0;
  for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i) {
    whole = whole * 10 + (text[i] - '0');
    if (whole > kMaxWholeSeconds) return std::nullopt;  // beyond int64 nanoseconds
    ++whole_digits;
  }
  TimeNs fraction = 0;
  std::size_t fraction_digits = 0;
  bool round_up = false;
  if (i < text.size() && text[i] == '.') {
    ++i;
    for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i) {
      if (fraction_digits < 9) {
        fraction = fraction * 10 + (text[i] - '0');
      } else if (fraction_digits == 9) {
        round_up = text[i] >= '5';
      }
      ++fraction_digits;
    }
  }
  if (i != text.size() || (whole_digits == 0 && fraction_digits == 0)) {
    // Accept scientific notation through strtod as a fallback (rare in logs).
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value) ||
        std::abs(value) > static_cast<double>(kMaxWholeSeconds)) {
      return std::nullopt;
    }
    return seconds_to_ns(value);
  }
  for (std::size_t d = fraction_digits; d < 9; ++d) fraction *= 10;
  TimeNs ns = whole * kNanosecondsPerSecond + fraction + (round_up ? 1 : 0);
  return negative ? -ns : ns;
}

std::optional<TimeNs> parse_nanoseconds(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size() || errno == ERANGE) return std::nullopt;
  return static_cast<TimeNs>(value);
}

std::string format_seconds(TimeNs t) {
  const bool negative = t < 0;
  const TimeNs magnitude = negative ? -t : t;
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%s%lld.%09lld", negative ? "-" : "",
                static_cast<long long>(magnitude / kNanosecondsPerSecond),
                static_cast<long long>(magnitude % kNanosecondsPerSecond));
  return buffer;
}

}  // namespace fmc
