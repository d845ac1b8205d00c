#include "apps/sweep_runner.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "apps/arg_parser.hpp"
#include "core/error.hpp"
#include "core/output_file.hpp"

extern char** environ;

namespace fmc {
namespace fs = std::filesystem;
namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_stop(int) { g_stop = 1; }

std::string self_executable() { return fs::read_symlink("/proc/self/exe").string(); }

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::vector<std::string> parse_csv_line(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

std::string last_line_of(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

std::string read_first_line(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

// A temporary name beside `path` no other process uses: Slurm tasks of one
// sweep write the same folder at the same time, and the rename is atomic.
std::string private_part(const std::string& path) {
  return path + ".part" + std::to_string(::getpid());
}

void write_status(const std::string& dir, const std::string& text) {
  const std::string part = private_part(dir + "/status");
  write_output_file(part, text + "\n");
  fs::rename(part, dir + "/status");  // whole or absent
}

// A run's folder is removed before the run starts again: only one this sweep
// wrote (with its command.txt), or an empty one; anything else is the user's.
void check_run_folder_is_ours(const std::string& dir) {
  std::error_code ignored;
  if (fs::exists(dir, ignored) && !fs::is_empty(dir, ignored) &&
      !fs::is_regular_file(dir + "/command.txt", ignored))
    throw Error(dir + ": exists and is no sweep run's folder (no command.txt); move it away or " +
                "give another --out");
}

// Starts `fmc-svil run ...` for `run` with its output in run.log, in its own
// process group (signals reach it through us, once).
pid_t spawn_run(const SweepSpec& spec, const SweepRun& run, const SweepLayout& layout) {
  const std::string dir = layout.run_dir(run.id);
  check_run_folder_is_ours(dir);
  std::error_code ignored;
  fs::remove_all(dir, ignored);  // a failed or interrupted attempt starts afresh
  fs::create_directories(dir);
  const std::vector<std::string> arguments = run_arguments(spec, run, layout);
  const std::string program = self_executable();
  {
    std::ofstream command(dir + "/command.txt");
    command << shell_quoted(program);
    for (const std::string& a : arguments) command << ' ' << shell_quoted(a);
    command << '\n';
    std::ofstream exact(dir + "/arguments.txt");  // one per line, for the resume check
    for (const std::string& a : arguments) exact << a << '\n';
  }
  std::vector<std::string> words{program};
  words.insert(words.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string log = dir + "/run.log";
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attributes, 0);
  pid_t pid = 0;
  const int error = posix_spawn(&pid, program.c_str(), &actions, &attributes, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (error != 0) throw Error("cannot start " + program + ": " + std::strerror(error));
  return pid;
}

// Records how the run's process ended; returns its status.
RunStatus record_exit(const SweepLayout& layout, const std::string& id, int wait_status) {
  const std::string dir = layout.run_dir(id);
  const int code = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
  if (code == 0) {
    write_status(dir, "done");
    return RunStatus::kDone;
  }
  if (code == 130 || code == 143 ||
      (WIFSIGNALED(wait_status) &&
       (WTERMSIG(wait_status) == SIGINT || WTERMSIG(wait_status) == SIGTERM))) {
    write_status(dir, "interrupted");
    return RunStatus::kInterrupted;
  }
  std::string message = last_line_of(dir + "/run.log");
  if (message.empty()) message = "no output";
  write_status(dir, "failed (exit " + std::to_string(code) + "): " + message);
  return RunStatus::kFailed;
}

std::optional<double> metric(const YAML::Node& root, const std::vector<std::string>& keys) {
  YAML::Node node = root;
  for (const std::string& k : keys) {
    if (!node.IsMap() || !node[k]) return std::nullopt;
    node.reset(node[k]);
  }
  try {
    return node.as<double>();
  } catch (const YAML::Exception&) {
    return std::nullopt;
  }
}

// Where a run's metrics.json keeps each trajectory's APE: `run` keys the
// online global trajectory "ape" (smoothed and svio beside it); `fuse` keys
// the smoothed one "ape" (online and odometry beside it).
struct ApePaths {
  std::vector<std::string> online, smoothed, local;
};
ApePaths ape_paths(const YAML::Node& metrics) {
  if (metrics.IsMap() && metrics["online"])
    return {{"online", "ape"}, {"ape"}, {"odometry", "ape"}};
  return {{"ape"}, {"smoothed", "ape"}, {"svio", "ape"}};
}
std::vector<std::string> with(std::vector<std::string> path, const std::string& last) {
  path.push_back(last);
  return path;
}

YAML::Node load_json(const std::string& path) {
  if (!fs::exists(path)) return YAML::Node();
  try {
    return YAML::LoadFile(path);  // JSON is YAML
  } catch (const YAML::Exception&) {
    return YAML::Node();
  }
}

std::string number_text(const std::optional<double>& v) {
  if (!v) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", *v);
  return buffer;
}

}  // namespace

const char* to_string(RunStatus status) {
  switch (status) {
    case RunStatus::kDone:
      return "done";
    case RunStatus::kFailed:
      return "failed";
    case RunStatus::kInterrupted:
      return "interrupted";
    case RunStatus::kMissing:
      break;
  }
  return "missing";
}

std::vector<std::string> run_arguments(const SweepSpec& spec, const SweepRun& run,
                                       const SweepLayout& layout) {
  std::vector<std::string> a;
  if (run.flight.logged()) {
    a = {"fuse",  spec.pipeline,          "--odom", run.flight.odom, "--fixes", run.flight.fixes,
         "--out", layout.run_dir(run.id), "--quiet"};
    if (!run.flight.gt.empty()) a.insert(a.end(), {"--gt", run.flight.gt});
    if (!run.flight.odom_cov.empty()) a.insert(a.end(), {"--odom-cov", run.flight.odom_cov});
    if (!run.flight.fixes_cov.empty()) a.insert(a.end(), {"--fixes-cov", run.flight.fixes_cov});
  } else {
    a = {"run",   spec.pipeline,          "--data", run.flight.data,
         "--out", layout.run_dir(run.id), "--quiet"};
  }
  if (run.flight.duration_s > 0.0) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%g", run.flight.duration_s);
    a.insert(a.end(), {"--duration", buffer});
  }
  for (const ConfigOverride& o : run.pipeline_overrides) a.insert(a.end(), {"--set", o.text()});
  for (const ConfigOverride& o : run.simulator_overrides)
    a.insert(a.end(), {"--sim-set", o.text()});
  if (!run.faults.empty()) a.insert(a.end(), {"--faults", run.faults});
  return a;
}

RunStatus read_run_status(const SweepLayout& layout, const std::string& id) {
  const std::string path = layout.run_dir(id) + "/status";
  if (!fs::exists(path)) return RunStatus::kMissing;
  const std::string line = read_first_line(path);
  if (line == "done") return RunStatus::kDone;
  if (line == "interrupted") return RunStatus::kInterrupted;
  return RunStatus::kFailed;
}

namespace {
// A run's arguments without the value of --out (the same folder may be named
// another way).
std::vector<std::string> comparable(const std::vector<std::string>& arguments) {
  std::vector<std::string> kept;
  for (std::size_t i = 0; i < arguments.size(); ++i) {
    if (arguments[i] == "--out") {
      ++i;
      continue;
    }
    kept.push_back(arguments[i]);
  }
  return kept;
}
}  // namespace

std::vector<std::string> changed_runs(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                      const SweepLayout& layout) {
  std::vector<std::string> changed;
  for (const SweepRun& run : runs) {
    const std::string path = layout.run_dir(run.id) + "/arguments.txt";
    if (read_run_status(layout, run.id) != RunStatus::kDone || !fs::exists(path)) continue;
    std::vector<std::string> then;
    std::ifstream in(path);
    for (std::string line; std::getline(in, line);) then.push_back(line);
    const std::vector<std::string> was = comparable(then);
    const std::vector<std::string> now = comparable(run_arguments(spec, run, layout));
    if (was == now) continue;
    std::size_t i = 0;
    while (i < was.size() && i < now.size() && was[i] == now[i]) ++i;
    const auto word = [](const std::vector<std::string>& w, std::size_t k) {
      return k < w.size() ? "'" + w[k] + "'" : std::string("nothing");
    };
    changed.push_back(run.id + " (ran with " + word(was, i) + " where this sweep gives " +
                      word(now, i) + ")");
  }
  return changed;
}

void write_run_index(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                     const SweepLayout& layout) {
  fs::create_directories(layout.out);
  const std::string part = private_part(layout.index_csv());
  {
    std::ofstream out(part);
    out << "run,flight,variant";
    for (const SweepAxis& axis : spec.axes) out << ',' << csv_field(axis.key);
    out << '\n';
    for (const SweepRun& run : runs) {
      out << csv_field(run.id) << ',' << csv_field(run.flight.name) << ','
          << csv_field(run.variant);
      for (const std::string& v : run.axis_values) out << ',' << csv_field(v);
      out << '\n';
    }
  }
  fs::rename(part, layout.index_csv());
}

RunStatus run_one(const SweepSpec& spec, const SweepRun& run, const SweepLayout& layout) {
  const pid_t pid = spawn_run(spec, run, layout);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return record_exit(layout, run.id, status);
}

LocalSweepResult run_sweep_locally(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                   const SweepLayout& layout, int jobs, bool quiet) {
  LocalSweepResult result;
  std::vector<const SweepRun*> pending;
  for (const SweepRun& run : runs) {
    if (read_run_status(layout, run.id) == RunStatus::kDone) {
      ++result.skipped;
    } else {
      check_run_folder_is_ours(layout.run_dir(run.id));  // before any run starts
      pending.push_back(&run);
    }
  }
  if (!quiet) {
    std::printf("sweep: %zu runs, %d already done, %zu to run, %d at a time\n", runs.size(),
                result.skipped, pending.size(), jobs);
    std::fflush(stdout);
  }
  // No SA_RESTART: a signal interrupts waitpid so it can be passed on.
  struct sigaction action {};
  action.sa_handler = on_stop;
  sigemptyset(&action.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &action, &old_int);
  sigaction(SIGTERM, &action, &old_term);
  g_stop = 0;

  struct Running {
    const SweepRun* run;
    std::chrono::steady_clock::time_point start;
  };
  std::map<pid_t, Running> running;
  std::size_t next = 0;
  bool forwarded = false;
  int finished = result.skipped;
  const auto total = static_cast<int>(runs.size());
  while (next < pending.size() || !running.empty()) {
    while (!g_stop && next < pending.size() && static_cast<int>(running.size()) < jobs) {
      const SweepRun* run = pending[next++];
      running[spawn_run(spec, *run, layout)] = {run, std::chrono::steady_clock::now()};
    }
    if (g_stop && !forwarded) {
      for (const auto& [pid, r] : running) kill(pid, SIGINT);
      forwarded = true;
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw Error(std::string("waitpid: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Running r = it->second;
    running.erase(it);
    const RunStatus s = record_exit(layout, r.run->id, status);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - r.start).count();
    ++finished;
    std::string detail;
    if (s == RunStatus::kDone) {
      ++result.done;
      const YAML::Node metrics = load_json(layout.run_dir(r.run->id) + "/metrics.json");
      if (const auto rmse = metric(metrics, with(ape_paths(metrics).online, "rmse"))) {
        detail = ", APE RMSE " + number_text(rmse) + " m";
      } else if (const auto svio = metric(metrics, {"svio", "ape", "rmse"})) {
        detail = ", SVIO APE RMSE " + number_text(svio) + " m";
      }
    } else if (s == RunStatus::kInterrupted) {
      result.interrupted = true;
    } else {
      ++result.failed;
      detail = ": " + read_first_line(layout.run_dir(r.run->id) + "/status");
    }
    if (!quiet) {
      const char* word = s == RunStatus::kDone          ? "done"
                         : s == RunStatus::kInterrupted ? "interrupted"
                                                        : "FAILED";
      std::printf("sweep: [%d/%d] %s %s (%.0f s%s)\n", finished, total, r.run->id.c_str(), word,
                  seconds, detail.c_str());
      std::fflush(stdout);
    }
  }
  result.interrupted = result.interrupted || g_stop;
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return result;
}

std::string submit_slurm_array(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                               const SweepLayout& layout, int max_parallel) {
  std::vector<std::string> missing;
  for (const SweepRun& run : runs)
    if (read_run_status(layout, run.id) != RunStatus::kDone) missing.push_back(run.id);
  if (missing.empty()) return "";
  const std::string dir = fs::absolute(layout.out).lexically_normal().string() + "/slurm";
  fs::create_directories(dir);
  {
    std::ofstream tasks(dir + "/tasks.txt");
    for (const std::string& id : missing) tasks << id << '\n';
  }
  const std::string script = dir + "/sweep.sbatch";
  {
    std::ofstream out(script);
    out << "#!/bin/bash\n"
        << "# Written by fmc-svil sweep --slurm: one array task per run not yet done\n"
        << "# (" << dir << "/tasks.txt); collect with: fmc-svil sweep --collect "
        << fs::absolute(layout.out).lexically_normal().string() << "\n"
        << "#SBATCH --job-name=fmc-sweep\n"
        << "#SBATCH --array=0-" << missing.size() - 1
        << (max_parallel > 0 ? "%" + std::to_string(max_parallel) : std::string()) << "\n"
        << "#SBATCH --output=" << dir << "/task_%a.log\n"
        << "#SBATCH --cpus-per-task=" << spec.slurm.cpus_per_task << "\n";
    if (!spec.slurm.partition.empty())
      out << "#SBATCH --partition=" << spec.slurm.partition << "\n";
    if (!spec.slurm.time.empty()) out << "#SBATCH --time=" << spec.slurm.time << "\n";
    if (!spec.slurm.mem.empty()) out << "#SBATCH --mem=" << spec.slurm.mem << "\n";
    for (const std::string& e : spec.slurm.extra) out << "#SBATCH " << e << "\n";
    out << "set -eu\n"
        << "RUN=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" " << shell_quoted(dir + "/tasks.txt")
        << ")\n"
        << "exec " << shell_quoted(self_executable()) << " sweep " << shell_quoted(spec.file)
        << " --out " << shell_quoted(fs::absolute(layout.out).lexically_normal().string())
        << " --run \"$RUN\"\n";
  }
  fs::permissions(script, fs::perms::owner_exec, fs::perm_options::add);
  const std::string command = "sbatch --parsable " + shell_quoted(script) + " 2>&1";
  std::string output;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw Error("cannot run sbatch");
  char buffer[512];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) output += buffer;
  const int status = pclose(pipe);
  while (!output.empty() && (output.back() == '\n' || output.back() == ' ')) output.pop_back();
  if (status != 0) {
    throw Error("sbatch " + script + " failed" + (output.empty() ? "" : ": " + output) +
                (WIFEXITED(status) && WEXITSTATUS(status) == 127 ? " (is Slurm installed?)" : ""));
  }
  return output.substr(0, output.find(';'));  // "jobid" or "jobid;cluster"
}

int collect_results(const SweepLayout& layout) {
  std::ifstream index(layout.index_csv());
  if (!index) throw InputError(layout.index_csv() + ": no run index (is this a sweep folder?)");
  std::string line;
  std::getline(index, line);
  const std::vector<std::string> header = parse_csv_line(line);
  if (header.size() < 3 || header[0] != "run")
    throw InputError(layout.index_csv() + ":1: expected the header run,flight,variant,...");
  const std::string part = private_part(layout.results_csv());
  std::ofstream out(part);
  for (std::size_t i = 0; i < header.size(); ++i) out << (i ? "," : "") << csv_field(header[i]);
  static const std::vector<std::string> kStatistics{"rmse", "mean", "median", "std", "min", "max"};
  out << ",status";
  for (const std::string& s : kStatistics) out << ",ape_" << s;
  out << ",smoothed_ape_rmse";
  for (const std::string& s : kStatistics) out << ",svio_ape_" << s;
  out << ",svio_restarts,svio_rebuilds,svio_degraded_s,path_length_m,duration_s,frames,real_time_"
         "factor,"
         "peak_resident_mib,error\n";
  int rows = 0, line_number = 1;
  while (std::getline(index, line)) {
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string> fields = parse_csv_line(line);
    if (fields.size() != header.size()) {
      throw InputError(layout.index_csv() + ":" + std::to_string(line_number) + ": expected " +
                       std::to_string(header.size()) + " fields, got " +
                       std::to_string(fields.size()));
    }
    const std::string dir = layout.run_dir(fields[0]);
    const RunStatus status = read_run_status(layout, fields[0]);
    for (std::size_t i = 0; i < fields.size(); ++i) out << (i ? "," : "") << csv_field(fields[i]);
    out << ',' << to_string(status);
    const YAML::Node metrics =
        status == RunStatus::kDone ? load_json(dir + "/metrics.json") : YAML::Node();
    const YAML::Node timing =
        status == RunStatus::kDone ? load_json(dir + "/timing.json") : YAML::Node();
    const auto [online, smoothed, local] = ape_paths(metrics);
    for (const std::string& s : kStatistics)
      out << ',' << number_text(metric(metrics, with(online, s)));
    out << ',' << number_text(metric(metrics, with(smoothed, "rmse")));
    for (const std::string& s : kStatistics)
      out << ',' << number_text(metric(metrics, with(local, s)));
    // The SVIO window's health (`run`'s metrics.json; absent from `fuse`'s).
    out << ',' << number_text(metric(metrics, {"svio", "restarts"})) << ','
        << number_text(metric(metrics, {"svio", "rebuilds"})) << ','
        << number_text(metric(metrics, {"svio", "health", "degraded_s"}));
    auto path_length = metric(metrics, {"path_length_m"});
    if (!path_length) path_length = metric(metrics, {"svio", "path_length_m"});
    out << ',' << number_text(path_length) << ',' << number_text(metric(metrics, {"duration_s"}))
        << ',' << number_text(metric(timing, {"frames"})) << ','
        << number_text(metric(timing, {"real_time_factor"})) << ','
        << number_text(metric(timing, {"peak_resident_mib"})) << ',';
    if (status == RunStatus::kFailed) out << csv_field(read_first_line(dir + "/status"));
    out << '\n';
    ++rows;
  }
  out.close();
  fs::rename(part, layout.results_csv());
  return rows;
}

}  // namespace fmc
