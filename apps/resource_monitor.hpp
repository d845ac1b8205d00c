// CPU and memory of this process over a run (paper Fig. 19), sampled in a
// background thread and written as CSV lines as it goes:
//   wall_s,cpu_percent,rss_mib   (cpu_percent of one core, since the last sample)
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace fmc {

class ResourceMonitor {
 public:
  // `append`: after the rows the file holds, without a header (a resumed
  // run; its wall_s starts at 0 again).
  ResourceMonitor(const std::string& csv_path, double period_s, bool append = false);
  ~ResourceMonitor();  // stops and joins the sampler
  ResourceMonitor(const ResourceMonitor&) = delete;
  ResourceMonitor& operator=(const ResourceMonitor&) = delete;

  // Current and peak resident set size of this process, MiB.
  static double resident_mib();
  static double peak_resident_mib();
  // User + system CPU time of this process, seconds.
  static double cpu_seconds();
  // An Error naming the CSV when a sample could not be written.
  void check();

 private:
  void run();
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::string path_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  double period_s_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace fmc
