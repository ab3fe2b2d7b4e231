// What the nanobind glue files (cpp/bindings/*.cpp) share: the scalar (every binding is double
// precision), its vector types, and builders of the rigid-body state and position setpoint that
// the Python side passes as separate arrays. No logic here.
#pragma once

#include "pregme/types.hpp"

namespace pregme::bindings {

using S = double;
using V3 = Vec3<S>;
using V4 = Vec4<S>;
using M3 = Mat3<S>;

/// A state struct with the rigid-body members p_W, v_W (NED, m, m/s), q_WB (scalar-first) and
/// omega_B (FRD, rad/s) set from the arguments; its other members keep their defaults.
template <class State>
State rigidBodyState(const V3& p_W, const V3& v_W, const V4& q_WB, const V3& omega_B) {
  State x;
  x.p_W = p_W;
  x.v_W = v_W;
  x.q_WB = q_WB;
  x.omega_B = omega_B;
  return x;
}

/// A setpoint struct with p_W, v_W, a_W (NED, m, m/s, m/s²) and yaw (rad) set from the arguments;
/// its other members keep their defaults.
template <class Setpoint>
Setpoint positionSetpoint(const V3& p_W, const V3& v_W, const V3& a_W, S yaw) {
  Setpoint sp;
  sp.p_W = p_W;
  sp.v_W = v_W;
  sp.a_W = a_W;
  sp.yaw = yaw;
  return sp;
}

}  // namespace pregme::bindings
