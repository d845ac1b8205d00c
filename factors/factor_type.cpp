#include "factors/factor_type.hpp"

#include <cmath>
#include <string>

#include "core/error.hpp"

namespace fmc {

void validate_record(const FactorType& type, const FactorRecord& record) {
  const auto fail = [&](const std::string& what) {
    throw Error("factor record of type '" + record.type + "' (group '" + record.group +
                "'): " + what);
  };
  if (!type.variable_arity() && record.keys.size() != type.state_kinds().size()) {
    fail("expects " + std::to_string(type.state_kinds().size()) + " state keys, has " +
         std::to_string(record.keys.size()));
  }
  if (type.measurement_size() != FactorType::kVariableSize &&
      static_cast<int>(record.measurement.size()) != type.measurement_size()) {
    fail("expects a measurement of " + std::to_string(type.measurement_size()) + " values, has " +
         std::to_string(record.measurement.size()));
  }
  const int n = type.residual_size();
  if (n == FactorType::kVariableSize) {
    if (record.sqrt_information.size() != 1)
      fail("expects a scalar sqrt-information (its residual size varies), has " +
           std::to_string(record.sqrt_information.size()) + " values");
  } else if (static_cast<int>(record.sqrt_information.size()) != n * n) {
    fail("expects a " + std::to_string(n) + "x" + std::to_string(n) + " sqrt-information, has " +
         std::to_string(record.sqrt_information.size()) + " values");
  }
  if (!(record.weight >= 0.0) || !std::isfinite(record.weight))
    fail("weight must be finite and >= 0");
  for (const double v : record.measurement) {
    if (!std::isfinite(v)) fail("measurement has a non-finite value");
  }
}

std::vector<double> identity_sqrt_information(int n) {
  std::vector<double> s(static_cast<std::size_t>(n * n), 0.0);
  for (int i = 0; i < n; ++i) s[static_cast<std::size_t>(i * n + i)] = 1.0;
  return s;
}

}  // namespace fmc
