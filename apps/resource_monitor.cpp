#include "apps/resource_monitor.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <fstream>

#include "core/error.hpp"
#include "core/output_file.hpp"

namespace fmc {

double ResourceMonitor::resident_mib() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

double ResourceMonitor::peak_resident_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

double ResourceMonitor::cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const auto seconds = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

ResourceMonitor::ResourceMonitor(const std::string& csv_path, double period_s, bool append)
    : path_(csv_path),
      file_(std::fopen(csv_path.c_str(), append ? "a" : "w")),
      period_s_(period_s) {
  if (!file_) throw InputError(csv_path + ": cannot write");
  if (!append) std::fprintf(file_.get(), "wall_s,cpu_percent,rss_mib\n");
  thread_ = std::thread([this] { run(); });
}

ResourceMonitor::~ResourceMonitor() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ResourceMonitor::check() {
  const std::lock_guard<std::mutex> lock(mutex_);  // the sampler writes under it
  check_output(file_.get(), path_);
}

void ResourceMonitor::run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  double last_wall = 0.0, last_cpu = cpu_seconds();
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    const bool stopping =
        wake_.wait_for(lock, std::chrono::duration<double>(period_s_), [this] { return stop_; });
    const double wall = std::chrono::duration<double>(Clock::now() - start).count();
    const double cpu = cpu_seconds();
    const double percent = wall > last_wall ? 100.0 * (cpu - last_cpu) / (wall - last_wall) : 0.0;
    std::fprintf(file_.get(), "%.3f,%.1f,%.1f\n", wall, percent, resident_mib());
    std::fflush(file_.get());
    last_wall = wall;
    last_cpu = cpu;
    if (stopping) return;
  }
}

}  // namespace fmc
