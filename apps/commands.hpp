// The fmc-svil subcommands. Each parses its own arguments (argv excludes the
// program and subcommand names) and returns the process exit code.
#pragma once

namespace fmc {

int run_run(int argc, const char* const* argv);
int run_fuse(int argc, const char* const* argv);
int run_eval(int argc, const char* const* argv);
int run_factors(int argc, const char* const* argv);
int run_simulate_drift(int argc, const char* const* argv);
int run_check_config(int argc, const char* const* argv);
int run_replay(int argc, const char* const* argv);
int run_simulate(int argc, const char* const* argv);
int run_lab(int argc, const char* const* argv);
int run_svio(int argc, const char* const* argv);
int run_sweep(int argc, const char* const* argv);
int run_bag(int argc, const char* const* argv);

}  // namespace fmc
