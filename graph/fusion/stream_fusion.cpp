#include "graph/fusion/stream_fusion.hpp"

#include "core/error.hpp"
#include "core/pose_manifold.hpp"

namespace fmc {
namespace {

const Matrix6d* lookup(const std::optional<CovarianceTable>& table, TimeNs t, const char* stream,
                       const std::string& file) {
  if (!table) return nullptr;
  const auto it = table->find(t);
  if (it == table->end()) {
    throw InputError((file.empty() ? std::string() : file + ": ") + stream +
                     " covariance sidecar has no line for stamp " + format_seconds(t) +
                     " s (a sidecar needs one per pose)");
  }
  return &it->second;
}

}  // namespace

void fuse_streams(GlobalPoseGraph& graph, const LoggedStreams& streams,
                  const FusionProgress& progress) {
  feed_streams(graph, streams, progress);
  graph.finish();
}

void feed_streams(GlobalPoseGraph& graph, const LoggedStreams& streams,
                  const FusionProgress& progress) {
  std::size_t next_fix = 0;
  std::vector<double> values(7);
  Eigen::MatrixXd covariance;
  for (std::size_t k = 0; k < streams.odometry.size(); ++k) {
    const StampedPose& odom = streams.odometry[k];
    while (next_fix < streams.fixes.size() && streams.fixes[next_fix].t <= odom.t) {
      const StampedPose& fix = streams.fixes[next_fix++];
      pose_to_parameters(fix.pose, values.data());
      const Matrix6d* cov =
          lookup(streams.fix_covariance, fix.t, "fixes", streams.fix_covariance_file);
      if (cov != nullptr) covariance = *cov;
      graph.add_measurement(streams.fixes_source, fix.t, values,
                            cov != nullptr ? &covariance : nullptr);
    }
    if (k > 0 && odom.t == streams.odometry[k - 1].t) {
      graph.note_duplicate_odometry();  // a repeated stamp carries no motion
      continue;
    }
    const Matrix6d* cov =
        lookup(streams.odometry_covariance, odom.t, "odometry", streams.odometry_covariance_file);
    if (cov != nullptr) covariance = *cov;
    graph.add_odometry(odom.t, odom.pose, cov != nullptr ? &covariance : nullptr,
                       streams.restarts.count(odom.t) > 0);
    if (progress) progress(k, streams.odometry.size(), graph.online_trajectory().back());
  }
  for (; next_fix < streams.fixes.size(); ++next_fix) {
    const StampedPose& fix = streams.fixes[next_fix];
    pose_to_parameters(fix.pose, values.data());
    const Matrix6d* cov =
        lookup(streams.fix_covariance, fix.t, "fixes", streams.fix_covariance_file);
    if (cov != nullptr) covariance = *cov;
    graph.add_measurement(streams.fixes_source, fix.t, values,
                          cov != nullptr ? &covariance : nullptr);
  }
}

}  // namespace fmc
