#include <cstdio>
#include <utility>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "core/error.hpp"
#include "core/trajectory_io.hpp"
#include "eval/trajectory_metrics.hpp"

namespace fmc {

int run_eval(int argc, const char* const* argv) {
  ArgParser args("eval",
                 "Absolute (APE) and relative (RPE) translation error of --est against --gt, with\n"
                 "evo's association, alignment and statistics. Reads TUM (t x y z qx qy qz qw,\n"
                 "seconds) and EuRoC CSV (t[ns], x, y, z, qw, qx, qy, qz, ...).");
  args.option("gt", "REF", "reference trajectory", std::nullopt, true);
  args.option("est", "EST", "estimated trajectory", std::nullopt, true);
  args.option("align", "MODE", "none | se3 | sim3 | origin", "none");
  args.option("t-max-diff", "S", "largest stamp gap of an associated pair, seconds", "0.01");
  args.option("rpe-delta", "N", "frames between RPE pairs", "1");
  args.flag("json", "print the result as one JSON object");
  if (!args.parse(argc, argv)) return 0;

  EvaluationOptions options;
  try {
    options.alignment = parse_alignment(args.get("align"));
  } catch (const Error& e) {
    throw UsageError(std::string("--align: ") + e.what());
  }
  options.t_max_diff_s = args.get_double("t-max-diff");
  options.rpe_delta = args.get_int("rpe-delta");
  if (options.rpe_delta < 1) throw UsageError("--rpe-delta must be >= 1");

  const Trajectory reference = read_trajectory(args.get("gt"));
  const Trajectory estimate = read_trajectory(args.get("est"));
  for (const auto& [file, trajectory] :
       {std::pair{args.get("gt"), &reference}, std::pair{args.get("est"), &estimate}})
    if (trajectory->empty()) throw InputError(file + ": no poses (empty or comments only)");
  const EvaluationResult result = evaluate(reference, estimate, options);
  if (args.flag_set("json")) {
    std::printf("%s\n", to_json(result, options).c_str());
    return 0;
  }
  std::printf("%zu pairs (of %zu reference, %zu estimated poses), alignment %s", result.pairs,
              reference.size(), estimate.size(), to_string(options.alignment));
  if (options.alignment == Alignment::kSim3) std::printf(", scale %.6f", result.alignment.scale);
  std::printf("\n%s\n%s\n%s\n", statistics_header().c_str(),
              format_statistics_row("APE (translation)", result.ape).c_str(),
              format_statistics_row("RPE (translation)", result.rpe).c_str());
  return 0;
}

}  // namespace fmc
