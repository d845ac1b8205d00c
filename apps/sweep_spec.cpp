#include "apps/sweep_spec.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/error.hpp"
#include "core/trajectory_io.hpp"

namespace fmc {
namespace {

bool is_simulator_config(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return ext == ".yaml" || ext == ".yml";
}

std::string absolute(const std::string& base_directory, const std::string& path) {
  return std::filesystem::absolute(resolve_path(base_directory, path)).lexically_normal().string();
}

// A value as one line of flow YAML (what --set takes).
std::string flow_text(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out.SetMapFormat(YAML::Flow);
  out.SetSeqFormat(YAML::Flow);
  out << node;
  return out.c_str();
}

// Characters safe in a directory name; the rest become '-'.
std::string sanitized(const std::string& text) {
  std::string out;
  for (const char c : text)
    out +=
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '+' || c == '-' || c == '_'
            ? c
            : '-';
  return out.empty() ? "-" : out;
}

// A name that is a plain folder name of its own: not ".", "..", hidden or
// with a path in it (a run's folder is removed and rewritten when it reruns).
bool is_plain_name(const std::string& name) {
  return !name.empty() && sanitized(name) == name && name.front() != '.';
}
constexpr const char* kPlainNameRule =
    "use letters, digits and . + - _ only, not starting with '.' (it names a folder)";

// The last plain name of a key path: fusion.factors[absolute_pose].weight.value -> value.
std::string last_name(const std::string& key) {
  std::string name, current;
  int depth = 0;
  for (const char c : key) {
    if (c == '[') ++depth;
    if (c == ']') --depth;
    if (depth > 0 || c == ']' || c == '[') continue;
    if (c == '.') {
      if (!current.empty()) name = current;
      current.clear();
    } else {
      current += c;
    }
  }
  return current.empty() ? name : current;
}

std::vector<ConfigOverride> overrides_of(const ConfigNode& node) {
  node.expect_map();
  std::vector<ConfigOverride> out;
  for (const std::string& key : node.keys()) out.push_back({key, flow_text(node.yaml()[key])});
  return out;
}

// The most values one axis may hold, and runs one sweep may make: beyond
// them a range is a typo (1..1000000), not a study.
constexpr long kMaxAxisValues = 10000;
constexpr std::size_t kMaxRuns = 100000;

// expand_range on a grid value; a range too large names the file and key.
std::vector<std::string> expand_range_at(const ConfigNode& node) {
  try {
    return expand_range(node.yaml().Scalar());
  } catch (const Error& e) {
    node.fail(e.what());
  }
}

}  // namespace

std::vector<std::string> expand_range(const std::string& text) {
  const auto dots = text.find("..");
  if (dots == std::string::npos) return {text};
  long first = 0, last = 0;
  try {
    std::size_t used_first = 0, used_last = 0;
    first = std::stol(text.substr(0, dots), &used_first);
    last = std::stol(text.substr(dots + 2), &used_last);
    if (used_first != dots || used_last != text.size() - dots - 2 || last < first) return {text};
  } catch (const std::exception&) {
    return {text};  // not a range of whole numbers: a value of its own
  }
  if (last - first >= kMaxAxisValues)
    throw Error("the range " + text + " holds more than " + std::to_string(kMaxAxisValues) +
                " values");
  std::vector<std::string> out;
  for (long v = first; v <= last; ++v) out.push_back(std::to_string(v));
  return out;
}

namespace {

// One `flights:` entry: a simulated or recorded input (data) or logged
// streams (odom, fixes, ...); `any_seed_path` is set by paths holding {seed}.
SweepFlight read_flight(const ConfigNode& f, const ConfigNode& root, bool* any_seed_path) {
  f.expect_keys({"name", "data", "duration", "odom", "fixes", "gt", "odom_cov", "fixes_cov"});
  SweepFlight flight;
  flight.name = f.get<std::string>("name");
  if (!is_plain_name(flight.name)) f["name"].fail(kPlainNameRule);
  if (f.has("data") == f.has("odom"))
    f.fail("give data (for fmc-svil run) or odom and fixes (for fmc-svil fuse)");
  if (f.has("odom")) {
    // Logged streams; paths holding {seed} are checked per run.
    const std::vector<std::pair<std::string, std::string*>> paths{{"odom", &flight.odom},
                                                                  {"fixes", &flight.fixes},
                                                                  {"gt", &flight.gt},
                                                                  {"odom_cov", &flight.odom_cov},
                                                                  {"fixes_cov", &flight.fixes_cov}};
    for (const auto& [key, target] : paths) {
      if (!f.has(key)) {
        if (key == "odom" || key == "fixes") f.fail("missing required key '" + key + "'");
        continue;
      }
      *target = absolute(root.directory(), f.get<std::string>(key));
      if (target->find("{seed}") != std::string::npos) {
        *any_seed_path = true;
      } else if (!std::filesystem::exists(*target)) {
        f[key].fail("no such file: " + *target);
      }
    }
    if (f.has("duration")) f["duration"].fail("applies to simulated flights only");
    return flight;
  }
  flight.data = absolute(root.directory(), f.get<std::string>("data"));
  if (!std::filesystem::exists(flight.data))
    f["data"].fail("no such file or directory: " + flight.data);
  flight.simulated = is_simulator_config(flight.data);
  flight.duration_s = f.get_or("duration", 0.0);
  if (flight.duration_s < 0.0) f["duration"].fail("must not be negative");
  if (flight.duration_s > 0.0 && !flight.simulated)
    f["duration"].fail("applies to simulated flights only");
  return flight;
}

// The `grid:` axes (a list of values or a range like 1..10 per key).
std::vector<SweepAxis> read_grid(const ConfigNode& grid, const std::vector<SweepFlight>& flights) {
  std::vector<SweepAxis> axes;
  grid.expect_map();
  for (const std::string& key : grid.keys()) {
    const ConfigNode values = grid[key];
    SweepAxis axis;
    axis.key = key;
    if (values.is_sequence()) {
      for (const ConfigNode& v : values.elements()) {
        for (const std::string& text :
             v.is_scalar() ? expand_range_at(v) : std::vector{flow_text(v.yaml())})
          axis.values.push_back(text);
      }
    } else if (values.is_scalar()) {
      axis.values = expand_range_at(values);
    } else {
      values.fail("expected a list of values or a range like 1..10");
    }
    if (axis.values.empty()) values.fail("no values");
    if (key.rfind("sim.", 0) == 0) {
      for (const SweepFlight& f : flights)
        if (!f.simulated)
          values.fail("sim.* keys vary the simulator, but flight '" + f.name + "' is recorded");
    }
    axes.push_back(axis);
  }
  // Labels: the key's last name, or the whole key where two would clash.
  std::map<std::string, int> uses;
  for (const SweepAxis& a : axes) ++uses[last_name(a.key)];
  for (SweepAxis& a : axes)
    a.label = uses[last_name(a.key)] > 1 ? sanitized(a.key) : sanitized(last_name(a.key));
  return axes;
}

std::vector<SweepVariant> read_variants(const ConfigNode& variants, const std::string& directory,
                                        const std::vector<SweepFlight>& flights) {
  std::vector<SweepVariant> out;
  std::set<std::string> names;
  for (const ConfigNode& v : variants.elements()) {
    v.expect_keys({"name", "set", "sim_set", "faults"});
    SweepVariant variant;
    variant.name = v.get<std::string>("name");
    if (!is_plain_name(variant.name)) v["name"].fail(kPlainNameRule);
    if (!names.insert(variant.name).second) v["name"].fail("two variants named " + variant.name);
    if (const auto set = v.find("set")) variant.pipeline = overrides_of(*set);
    if (const auto set = v.find("sim_set")) variant.simulator = overrides_of(*set);
    if (const auto faults = v.find("faults")) {
      variant.faults = absolute(directory, faults->as<std::string>());
      if (!file_exists(variant.faults)) (*faults).fail("no such file: " + variant.faults);
      for (const SweepFlight& flight : flights)
        if (flight.logged())
          (*faults).fail("faults go into a run's input; flight " + flight.name +
                         " is logged streams (fuse)");
    }
    out.push_back(variant);
  }
  return out;
}

SlurmSettings read_slurm(const ConfigNode& slurm) {
  SlurmSettings out;
  slurm.expect_keys({"partition", "time", "mem", "cpus_per_task", "extra"});
  out.partition = slurm.get_or<std::string>("partition", "");
  out.time = slurm.get_or<std::string>("time", "");
  out.mem = slurm.get_or<std::string>("mem", "");
  out.cpus_per_task = slurm.get_or("cpus_per_task", 2);
  if (out.cpus_per_task < 1) slurm["cpus_per_task"].fail("must be at least 1");
  if (const auto extra = slurm.find("extra"))
    for (const ConfigNode& e : extra->elements()) out.extra.push_back(e.as<std::string>());
  return out;
}

}  // namespace

SweepSpec read_sweep_spec(const std::string& path) {
  const ConfigNode root = ConfigNode::load_file(path);
  root.expect_keys({"pipeline", "set", "sim_set", "flights", "grid", "variants", "slurm"});
  SweepSpec spec;
  spec.file = std::filesystem::absolute(path).lexically_normal().string();
  spec.pipeline = absolute(root.directory(), root.get<std::string>("pipeline"));
  if (!std::filesystem::is_regular_file(spec.pipeline))
    root["pipeline"].fail("no such file: " + spec.pipeline);
  if (const auto set = root.find("set")) spec.pipeline_set = overrides_of(*set);
  if (const auto set = root.find("sim_set")) spec.simulator_set = overrides_of(*set);

  std::set<std::string> flight_names;
  bool any_seed_path = false;
  for (const ConfigNode& f : root["flights"].elements()) {
    spec.flights.push_back(read_flight(f, root, &any_seed_path));
    if (!flight_names.insert(spec.flights.back().name).second)
      f["name"].fail("two flights named " + spec.flights.back().name);
  }
  if (spec.flights.empty()) root["flights"].fail("name at least one flight");
  if (const auto grid = root.find("grid")) spec.axes = read_grid(*grid, spec.flights);
  if (any_seed_path && std::none_of(spec.axes.begin(), spec.axes.end(),
                                    [](const SweepAxis& a) { return a.key == "seed"; }))
    root["flights"].fail("a path holds {seed} but the grid has no seed axis");
  if (const auto variants = root.find("variants"))
    spec.variants = read_variants(*variants, root.directory(), spec.flights);
  if (const auto slurm = root.find("slurm")) spec.slurm = read_slurm(*slurm);

  // Every run's overrides must lead somewhere in the pipeline (a wrong list
  // selector is reported now, not by each run).
  std::size_t runs = spec.flights.size() * std::max<std::size_t>(1, spec.variants.size());
  for (const SweepAxis& axis : spec.axes) {
    runs *= axis.values.size();
    if (runs > kMaxRuns)
      root["grid"].fail("more than " + std::to_string(kMaxRuns) + " runs (flights x variants x " +
                        "the grid's values)");
  }
  for (const SweepRun& run : spec.runs()) {
    try {
      ConfigNode::load_file(spec.pipeline, run.pipeline_overrides);
    } catch (const ConfigError& e) {
      throw ConfigError(spec.file + ": run " + run.id + ": " + e.what());
    }
  }
  return spec;
}

std::vector<SweepRun> SweepSpec::runs() const {
  // The grid's combinations, the last axis varying fastest.
  std::vector<std::vector<std::size_t>> combinations{{}};
  for (const SweepAxis& axis : axes) {
    std::vector<std::vector<std::size_t>> next;
    for (const auto& partial : combinations) {
      for (std::size_t i = 0; i < axis.values.size(); ++i) {
        next.push_back(partial);
        next.back().push_back(i);
      }
    }
    combinations = std::move(next);
  }
  const std::vector<SweepVariant> variant_list =
      variants.empty() ? std::vector<SweepVariant>{SweepVariant{}} : variants;

  std::vector<SweepRun> out;
  std::map<std::string, int> ids;
  for (const SweepFlight& flight : flights) {
    for (const SweepVariant& variant : variant_list) {
      for (const auto& combination : combinations) {
        SweepRun run;
        run.flight = flight;
        run.variant = variant.name;
        run.faults = variant.faults;
        run.pipeline_overrides = pipeline_set;
        run.pipeline_overrides.insert(run.pipeline_overrides.end(), variant.pipeline.begin(),
                                      variant.pipeline.end());
        if (flight.simulated) {
          run.simulator_overrides = simulator_set;
          run.simulator_overrides.insert(run.simulator_overrides.end(), variant.simulator.begin(),
                                         variant.simulator.end());
        }
        std::string id = flight.name + (variant.name.empty() ? "" : "_" + variant.name);
        for (std::size_t a = 0; a < axes.size(); ++a) {
          const SweepAxis& axis = axes[a];
          const std::string& value = axis.values[combination[a]];
          run.axis_values.push_back(value);
          id += "_" + axis.label + "=" + sanitized(value);
          if (axis.key == "seed") {
            run.pipeline_overrides.push_back({"seed", value});
            if (flight.simulated) run.simulator_overrides.push_back({"seed", value});
          } else if (axis.key.rfind("sim.", 0) == 0) {
            run.simulator_overrides.push_back({axis.key.substr(4), value});
          } else {
            run.pipeline_overrides.push_back({axis.key, value});
          }
        }
        for (std::size_t a = 0; a < axes.size(); ++a) {
          if (axes[a].key != "seed") continue;
          for (std::string* path : {&run.flight.odom, &run.flight.fixes, &run.flight.gt,
                                    &run.flight.odom_cov, &run.flight.fixes_cov}) {
            for (auto at = path->find("{seed}"); at != std::string::npos; at = path->find("{seed}"))
              path->replace(at, 6, run.axis_values[a]);
          }
        }
        const int n = ++ids[id];
        run.id = n == 1 ? id : id + "_" + std::to_string(n);
        out.push_back(std::move(run));
      }
    }
  }
  return out;
}

}  // namespace fmc
