// pregme/px4/attitude_control.hpp — PX4 v1.13 attitude control (reference/px4-v1.13-cascade.md §2):
// the reduced-attitude P law of Brescianini, Hehn & D'Andrea (2013) as PX4 runs it, with the yaw
// weight and the rate limits.
//
// Conventions: Hamilton, scalar-first (w, x, y, z); q maps body (FRD) to world (NED). Rates in
// rad/s about the body axes. Templated on the scalar, no heap, no exceptions.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme::px4 {

/// Conjugate (= inverse for a unit quaternion).
template <typename S>
Vec4<S> quatConjugate(const Vec4<S>& q) { return Vec4<S>(q(0), -q(1), -q(2), -q(3)); }

/// The same rotation with w >= 0.
template <typename S>
Vec4<S> quatCanonical(const Vec4<S>& q) { return q(0) < S(0) ? Vec4<S>(-q) : q; }

/// Third column of R(q): the body z axis in the world frame.
template <typename S>
Vec3<S> quatDcmZ(const Vec4<S>& q) {
  const S w = q(0), x = q(1), y = q(2), z = q(3);
  return Vec3<S>(S(2) * (w * y + x * z), S(2) * (y * z - w * x), w * w - x * x - y * y + z * z);
}

/// The shortest-arc rotation taking direction src to direction dst (both non-zero), with the
/// half-way construction q = (src·dst + ‖src‖‖dst‖, src × dst) normalised. For opposite vectors
/// the axis is src × (the world axis least aligned with src).
template <typename S>
Vec4<S> quatShortestArc(const Vec3<S>& src, const Vec3<S>& dst, S eps = S(1e-5)) {
  Vec3<S> cr = src.cross(dst);
  const S dt = src.dot(dst);
  Vec4<S> q;
  if (cr.norm() < eps && dt < S(0)) {
    const Vec3<S> a = src.cwiseAbs();
    Vec3<S> axis;
    if (a(0) < a(1)) axis = a(0) < a(2) ? Vec3<S>(1, 0, 0) : Vec3<S>(0, 0, 1);
    else axis = a(1) < a(2) ? Vec3<S>(0, 1, 0) : Vec3<S>(0, 0, 1);
    cr = src.cross(axis);
    q(0) = S(0);
  } else {
    q(0) = dt + std::sqrt(src.squaredNorm() * dst.squaredNorm());
  }
  q.template tail<3>() = cr;
  return q / q.norm();
}

template <typename S>
struct AttitudeControlParams {
  Vec3<S> gain{S(6.5), S(6.5), S(2.8)};  ///< MC_ROLL_P, MC_PITCH_P, MC_YAW_P [1/s]
  S yaw_weight{S(0.4)};                   ///< MC_YAW_WEIGHT, clamped to [0, 1]
  Vec3<S> rate_max{S(220.0 * M_PI / 180.0), S(220.0 * M_PI / 180.0),
                   S(200.0 * M_PI / 180.0)};  ///< MC_{ROLL,PITCH,YAW}RATE_MAX [rad/s]
};

template <typename S>
class AttitudeControl {
 public:
  explicit AttitudeControl(const AttitudeControlParams<S>& p = {}) { setParams(p); }

  void setParams(const AttitudeControlParams<S>& p) {
    p_ = p;
    p_.yaw_weight = std::clamp(p.yaw_weight, S(0), S(1));
    // The yaw gain is divided by the weight so that small yaw errors keep MC_YAW_P.
    gain_ = p_.gain;
    if (p_.yaw_weight > S(1e-4)) gain_(2) /= p_.yaw_weight;
  }
  const AttitudeControlParams<S>& params() const { return p_; }

  /// Body rate setpoint [rad/s] from the attitude q, the setpoint q_sp and the yaw-rate
  /// feed-forward about the world z axis [rad/s] (NaN = none).
  Vec3<S> update(const Vec4<S>& q_in, const Vec4<S>& q_sp_in, S yawspeed_ff) const {
    const Vec4<S> q = q_in / q_in.norm();
    const Vec4<S> qd = q_sp_in / q_sp_in.norm();
    // Reduced attitude: rotate the current thrust axis onto the desired one (world frame).
    const Vec3<S> e_z = quatDcmZ(q);
    const Vec3<S> e_z_d = quatDcmZ(qd);
    Vec4<S> qd_red = quatShortestArc(e_z, e_z_d);
    if (std::abs(qd_red(1)) > S(1) - S(1e-5) || std::abs(qd_red(2)) > S(1) - S(1e-5)) {
      qd_red = qd;  // thrust axes opposite: the full attitude already gives the right answer
    } else {
      qd_red = quatMultiply(qd_red, q);
    }
    // Mix in only the yaw_weight fraction of the remaining (yaw) rotation.
    Vec4<S> q_mix = quatCanonical(Vec4<S>(quatMultiply(quatConjugate(qd_red), qd)));
    q_mix(0) = std::clamp(q_mix(0), S(-1), S(1));
    q_mix(3) = std::clamp(q_mix(3), S(-1), S(1));
    const S w = p_.yaw_weight;
    const Vec4<S> yaw_part(std::cos(w * std::acos(q_mix(0))), S(0), S(0), std::sin(w * std::asin(q_mix(3))));
    const Vec4<S> qd_mixed = quatMultiply(qd_red, yaw_part);
    // Error: 2·Im of the rotation from q to the mixed setpoint (= 2 sin(angle/2)·axis).
    const Vec4<S> qe = quatCanonical(Vec4<S>(quatMultiply(quatConjugate(q), qd_mixed)));
    const Vec3<S> e = S(2) * qe.template tail<3>();
    Vec3<S> rate_sp = gain_.cwiseProduct(e);
    if (std::isfinite(yawspeed_ff)) {
      rate_sp += quatDcmZ(quatConjugate(q)) * yawspeed_ff;  // world z in the body frame
    }
    for (int i = 0; i < 3; ++i) rate_sp(i) = std::clamp(rate_sp(i), -p_.rate_max(i), p_.rate_max(i));
    return rate_sp;
  }

 private:
  AttitudeControlParams<S> p_;
  Vec3<S> gain_;
};

}  // namespace pregme::px4
