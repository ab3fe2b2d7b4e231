// What the nanobind glue files (cpp/bindings/*.cpp) share: the scalar (every binding is double
// precision), its vector types, and builders of the rigid-body state and position setpoint that
// the Python side passes as separate arrays. No logic here.
#pragma once

#include <string>

#include <nanobind/nanobind.h>

#include "pregme/rotor_count.hpp"
#include "pregme/types.hpp"

namespace pregme::bindings {

using S = double;
using V3 = Vec3<S>;
using V4 = Vec4<S>;
using M3 = Mat3<S>;
using VX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
using PosX = Eigen::Matrix<S, Eigen::Dynamic, 3>;  ///< rotor positions, one row per rotor

/// N of a rotor layout given as positions (N, 3) and spins (N,): 4, 6 or 8, else one clear error.
inline int rotorCount(const PosX& pos, const VX& spin, const char* what) {
  const int n = static_cast<int>(pos.rows());
  if (!rotorCountSupported(n))
    throw nanobind::value_error((std::string(what) + ": " + std::to_string(n) +
                                 " rotors; the controllers are built for 4, 6 or 8").c_str());
  if (spin.size() != n)
    throw nanobind::value_error((std::string(what) + ": " + std::to_string(spin.size()) + " spins for " +
                                 std::to_string(n) + " rotor positions").c_str());
  return n;
}

/// Call f(std::integral_constant<int, N>{}) for the run-time rotor count n (4, 6 or 8).
template <class F>
decltype(auto) withRotorCount(int n, F&& f) {
  switch (n) {
    case 4: return f(std::integral_constant<int, 4>{});
    case 6: return f(std::integral_constant<int, 6>{});
    default: return f(std::integral_constant<int, 8>{});  // rotorCount() admits 4, 6, 8 only
  }
}

/// Quad X in PX4 order (the default layout of the Python parameter objects).
inline PosX quadXPos() {
  PosX p(4, 3);
  p << 1, 1, 0, -1, -1, 0, 1, -1, 0, -1, 1, 0;
  return p;
}
inline VX quadXSpin() {
  VX s(4);
  s << 1, 1, -1, -1;
  return s;
}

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
