#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "apps/arg_parser.hpp"
#include "apps/commands.hpp"
#include "apps/lab_experiment.hpp"
#include "apps/progress.hpp"
#include "core/output_file.hpp"

namespace fmc {

int run_lab(int argc, const char* const* argv) {
  ArgParser args(
      "lab CONFIG",
      "The laboratory experiment of Sec. 4.1 (Table 2, Figs. 7-9) on rendered images: a static\n"
      "stereo camera at distances and angles from the single tag (Case 1) and the 2x2 bundle\n"
      "(Cases 2-4), each station held for hold_s with fresh sensor noise per frame. Writes\n"
      "DIR/lab_results.csv, DIR/summary.json and, with python3-matplotlib, DIR/lab_*.png.");
  args.positional("CONFIG", "lab YAML (see configs/lab/atm_cases.yaml)");
  args.option("out", "DIR", "output directory (created)", std::nullopt, true);
  args.option("hold", "S", "override hold_s (seconds per station)");
  args.flag("no-plots", "skip the PNG plots");
  args.flag("summarize", "only summarise (and plot) the DIR/lab_results.csv of an earlier run");
  args.flag("verbose", "echo every config value read");
  args.flag("quiet", "no progress output");
  if (!args.parse(argc, argv)) return 0;
  set_config_echo(args.flag_set("verbose"));
  LabConfig config = read_lab_config(ConfigNode::load_file(args.get("CONFIG")));
  if (args.find("hold")) config.hold_s = args.get_double("hold");
  const std::string out = args.get("out");
  std::filesystem::create_directories(out);
  std::vector<LabResult> results;
  if (args.flag_set("summarize")) {
    results = read_lab_results_csv(out + "/lab_results.csv");
  } else {
    const ProgressLine progress("lab", "station", args.flag_set("quiet"));
    results = run_lab_experiment(
        config, [&](std::size_t done, std::size_t total) { progress.update(done, total); });
    write_lab_results_csv(out + "/lab_results.csv", results);
  }
  std::string table;
  write_output_file(out + "/summary.json", lab_summary_json(config, results, &table));
  std::printf("%s", table.c_str());
  std::printf("wrote %s/lab_results.csv, %s/summary.json\n", out.c_str(), out.c_str());
  std::fflush(stdout);
  if (!args.flag_set("no-plots")) {
    const std::string script = std::string(FMC_SCRIPTS_DIR) + "/plot_lab.py";
    const std::string command = "/usr/bin/python3 " + script + " " + out;
    if (std::system(command.c_str()) != 0)
      std::fprintf(stderr, "lab: plotting failed (%s); the CSV and JSON are written\n",
                   command.c_str());
  }
  return 0;
}

}  // namespace fmc
