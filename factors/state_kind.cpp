#include "factors/state_kind.hpp"

#include "core/pose_manifold.hpp"

namespace fmc {
namespace {

const PoseManifold pose_manifold;

}  // namespace

// Constant-initialised (names, sizes and an address): usable from any other
// static initialiser.
const StateKind StateKind::kPose{"pose", 7, 6, &pose_manifold};
const StateKind StateKind::kSpeedBias{"speed_bias", 9, 9, nullptr};
const StateKind StateKind::kInverseDepth{"inverse_depth", 1, 1, nullptr};
const StateKind StateKind::kTagResponse{"tag_response", 2, 2, nullptr};
const StateKind StateKind::kWorldAnchor{"world_anchor", 4, 4, nullptr};

bool is_shared_state_kind(const StateKind& kind) {
  return kind != StateKind::kPose && kind != StateKind::kSpeedBias &&
         kind != StateKind::kInverseDepth && kind != StateKind::kTagResponse &&
         kind.manifold == nullptr;
}

}  // namespace fmc
