// Reprocessing of logged odometry and tag-fix streams through the global pose
// graph, in timestamp order, as it would run online.
#pragma once

#include <functional>
#include <optional>
#include <set>

#include "core/trajectory_io.hpp"
#include "graph/fusion/global_pose_graph.hpp"

namespace fmc {

struct LoggedStreams {
  Trajectory odometry;                                 // IR frame
  std::optional<CovarianceTable> odometry_covariance;  // motion since the previous pose
  Trajectory fixes;                                    // world frame, source "atm"
  std::optional<CovarianceTable> fix_covariance;
  std::string odometry_covariance_file, fix_covariance_file;  // named in errors
  std::string fixes_source = "atm";
  // Odometry stamps where SVIO's window restarted (add_odometry's after_restart).
  std::set<TimeNs> restarts;
};

// Called after each odometry pose with (index, count, online world pose).
using FusionProgress = std::function<void(std::size_t, std::size_t, const StampedPose&)>;

// Feeds every stream into `graph` in time order (fixes before odometry at the
// same stamp) and finishes it. A covariance table must hold every stamp of its
// stream; a missing one is an error naming the stamp.
void fuse_streams(GlobalPoseGraph& graph, const LoggedStreams& streams,
                  const FusionProgress& progress = {});
// The same without finishing: the graph goes on taking measurements online
// (a resumed run).
void feed_streams(GlobalPoseGraph& graph, const LoggedStreams& streams,
                  const FusionProgress& progress = {});

}  // namespace fmc
