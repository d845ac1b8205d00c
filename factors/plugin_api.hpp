// What a run-time factor plugin exports. Build a shared library linking
// fmc_factors that defines, with C linkage:
//
//   extern "C" int fmc_plugin_abi_version() { return fmc::kPluginAbiVersion; }
//   extern "C" void fmc_register_plugin(fmc::Registries& registries) { ... }
//
// and name it in a pipeline config: `plugins: [path/to/libmy_factor.so]`.
#pragma once

#include "factors/registries.hpp"

namespace fmc {
constexpr int kPluginAbiVersion = 1;
}

extern "C" {
using FmcPluginAbiVersionFn = int (*)();
using FmcRegisterPluginFn = void (*)(fmc::Registries&);
}
