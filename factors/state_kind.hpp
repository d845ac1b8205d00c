// What a factor may tie: a kind of state, named as graph files write it, with
// its parameter-block and tangent sizes and its manifold. The built-in kinds
// are the constants below; a plugin defines its own (a camera-IMU time offset,
// the world anchor of a tag map) and registers it (Registries::state_kinds),
// and every graph then holds such states and solves factors on them.
#pragma once

#include <ceres/manifold.h>

#include <cstring>

namespace fmc {

struct StateKind {
  const char* name = "";
  int parameter_size = 0;
  int tangent_size = 0;
  // Null: Euclidean. Not owned: it lives as long as the process (a
  // plugin's library stays loaded, RTLD_NODELETE).
  const ceres::Manifold* manifold = nullptr;

  // [p, q_xyzw] on R^3 x SO(3) (core/pose_manifold.hpp).
  static const StateKind kPose;
  // [v, b_a, b_g], Euclidean.
  static const StateKind kSpeedBias;
  // A landmark's inverse depth along its anchor bearing, 1/m.
  static const StateKind kInverseDepth;
  // One tag's black level and contrast in one camera [a, b] (DN), Euclidean.
  static const StateKind kTagResponse;
  // The world anchor of the odometry frame IR, [p, yaw]: T_world_IR =
  // [R_z(yaw), p], both frames gravity-aligned (4 dof), Euclidean; one state
  // shared by a graph's tightly coupled tag factors.
  static const StateKind kWorldAnchor;
};

// Kinds are told apart by name: a plugin's kind must not reuse one.
inline bool operator==(const StateKind& a, const StateKind& b) {
  return a.name == b.name || std::strcmp(a.name, b.name) == 0;
}
inline bool operator!=(const StateKind& a, const StateKind& b) { return !(a == b); }

// Whether a graph holds one state of `kind` shared by all its factors (a
// plugin's barometer zero, a camera-IMU time offset) rather than one per
// keyframe, pose or landmark: a Euclidean kind that is none of the built-in
// ones. Such a state starts at zero and is never fixed or marginalised away.
bool is_shared_state_kind(const StateKind& kind);

// The manifold of `kind` as Ceres' setters take it (they do not modify it).
inline ceres::Manifold* mutable_manifold(const StateKind& kind) {
  return const_cast<ceres::Manifold*>(kind.manifold);
}

}  // namespace fmc
