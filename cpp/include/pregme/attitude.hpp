// pregme/attitude.hpp — desired attitude from the force vector, attitude error and its kinematics.
//
// Conventions: types.hpp (NED/FRD, R maps body to world, Hamilton scalar-first quaternions).
//
// Desired attitude (DESIGN.md, corrected): b3 = T_vec/‖T_vec‖, a = [cos ψ_d, sin ψ_d, 0],
//   b2 = b3×a/‖b3×a‖, b1 = b2×b3, R_d = [b1 b2 b3] as COLUMNS (hover at ψ_d = 0 gives I).
// Attitude error: R̃ = R_dᵀR, q̃ = (q̃0, q̃_v) = quat(R̃) with q̃0 >= 0 (robust conversion).
// Relative rate (body frame): ω̃ = ω − R̃ᵀω_d with ω_d = (R_dᵀR_d')^∨ (desired body frame).
// Kinematics: q̃_v' = ½Qω̃, q̃0' = −½q̃_vᵀω̃, Q = q̃0 I + [q̃_v]x, (R̃ᵀ)' = −[ω]x R̃ᵀ + R̃ᵀ[ω_d]x.
// Drift term of q̃_v'' = f + ½Q I⁻¹τ + ½QΔ_ω:
//   f = ½Q'ω̃ − ½Q I⁻¹(ω×Iω) − ½Q(R̃ᵀ)'ω_d − ½Q R̃ᵀω_d'.
#pragma once

#include <cmath>

#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme {

/// Result of desiredAttitude().
template <typename S>
struct DesiredAttitude {
  Mat3<S> R_d = Mat3<S>::Identity();
  S thrust = S(0);                 ///< T = ‖T_vec‖, N
  bool zero_thrust = false;        ///< ‖T_vec‖ below the threshold: b3 taken from the fallback
  bool heading_singular = false;   ///< b3 ∥ a: b2 taken from the fallback heading
};

/// R_d from the force vector T_vec (world, N) and the desired yaw ψ_d (rad).
///
/// Guards: if ‖T_vec‖ < min_thrust, b3 = the third column of R_fallback (the previous R_d);
/// if ‖b3×a‖ < 1e-3 (thrust axis along the heading), b2 = b3 × (the fallback's first column),
/// and, if that is degenerate too, the fallback's second column projected. Flags report it.
/// cos_yaw, sin_yaw: the heading of ψ_d (the controller keeps them while ψ_d is unchanged).
template <typename S>
DesiredAttitude<S> desiredAttitude(const Vec3<S>& T_vec, S cos_yaw, S sin_yaw,
                                   const Mat3<S>& R_fallback, S min_thrust) {
  DesiredAttitude<S> out;
  out.thrust = T_vec.norm();
  Vec3<S> b3;
  if (!(out.thrust >= min_thrust) || !std::isfinite(out.thrust)) {
    out.zero_thrust = true;
    b3 = R_fallback.col(2);
  } else {
    b3 = T_vec / out.thrust;
  }
  const Vec3<S> a(cos_yaw, sin_yaw, S(0));
  Vec3<S> c = b3.cross(a);
  S cn = c.norm();
  const S kSingular = S(1e-3);
  if (cn < kSingular) {
    out.heading_singular = true;
    c = b3.cross(Vec3<S>(R_fallback.col(0)));
    cn = c.norm();
    if (cn < kSingular) {
      c = Vec3<S>(R_fallback.col(1)) - b3 * b3.dot(R_fallback.col(1));
      cn = c.norm();
    }
  }
  const Vec3<S> b2 = c / cn;
  const Vec3<S> b1 = b2.cross(b3);
  out.R_d.col(0) = b1;
  out.R_d.col(1) = b2;
  out.R_d.col(2) = b3;
  return out;
}

template <typename S>
DesiredAttitude<S> desiredAttitude(const Vec3<S>& T_vec, S yaw, const Mat3<S>& R_fallback,
                                   S min_thrust) {
  return desiredAttitude(T_vec, S(std::cos(yaw)), S(std::sin(yaw)), R_fallback, min_thrust);
}

/// Q = q̃0 I + [q̃_v]x.
template <typename S>
Mat3<S> quatKinematicsMatrix(const Vec4<S>& q) {
  return q(0) * Mat3<S>::Identity() + skew(Vec3<S>(q.template tail<3>()));
}

/// Attitude error quantities at one instant.
template <typename S>
struct AttitudeError {
  Mat3<S> R_err = Mat3<S>::Identity();  ///< R̃ = R_dᵀR
  Vec4<S> q_err = Vec4<S>(S(1), S(0), S(0), S(0));  ///< q̃, q̃0 >= 0
  Vec3<S> omega_err = Vec3<S>::Zero();  ///< ω̃ = ω − R̃ᵀω_d, body, rad/s
  Mat3<S> Q = Mat3<S>::Identity();      ///< Q(q̃)
  Vec3<S> qv_dot = Vec3<S>::Zero();     ///< q̃_v' = ½Qω̃
  S q0_dot = S(0);                      ///< q̃0' = −½q̃_vᵀω̃
};

/// R̃, q̃, ω̃, Q and the kinematics from R (body→world), R_d, ω (body) and ω_d (desired body).
template <typename S>
AttitudeError<S> attitudeError(const Mat3<S>& R, const Mat3<S>& R_d, const Vec3<S>& omega,
                               const Vec3<S>& omega_d) {
  AttitudeError<S> a;
  a.R_err = R_d.transpose() * R;
  a.q_err = quatFromRotation(a.R_err);
  a.omega_err = omega - a.R_err.transpose() * omega_d;
  a.Q = quatKinematicsMatrix(a.q_err);
  const Vec3<S> qv = a.q_err.template tail<3>();
  a.qv_dot = S(0.5) * (a.q_err(0) * a.omega_err + qv.cross(a.omega_err));  // ½Qω̃
  a.q0_dot = S(-0.5) * qv.dot(a.omega_err);
  return a;
}

/// q̃ = quat(R_dᵀR) from the unit quaternions of R_d and R: q̃ = q_d* ⊗ q, sign chosen so that
/// q̃0 >= 0 (what quatFromRotation(R_dᵀR) gives, without the 3×3 product and its square root).
template <typename S>
Vec4<S> quatError(const Vec4<S>& q_d, const Vec4<S>& q) {
  const Vec3<S> dv = q_d.template tail<3>(), v = q.template tail<3>();
  const S w = q_d(0) * q(0) + dv.dot(v);
  const Vec3<S> u = q_d(0) * v - q(0) * dv - dv.cross(v);
  Vec4<S> e(w, u(0), u(1), u(2));
  return w < S(0) ? Vec4<S>(-e) : e;
}

/// The drift term f (below) from its parts, all in the body frame: q̃ and its rates, ω̃, ω,
/// R̃ᵀω_d, R̃ᵀω_d' and I⁻¹(ω×Iω) (the controller has them at hand: it reuses ω×Iω as the next
/// observer input and rotates ω_d, ω_d' from the world frame).
template <typename S>
Vec3<S> attitudeDriftFrom(const Vec4<S>& q_err, const Vec3<S>& qv_dot, S q0_dot, const Vec3<S>& omega_err,
                          const Vec3<S>& omega, const Vec3<S>& omega_d_body, const Vec3<S>& omega_d_dot_body,
                          const Vec3<S>& inertia_inv_gyro) {
  const Vec3<S> qv = q_err.template tail<3>();
  const Vec3<S> inner = inertia_inv_gyro - omega.cross(omega_d_body) + omega_d_dot_body;
  return S(0.5) * (q0_dot * omega_err + qv_dot.cross(omega_err) - (q_err(0) * inner + qv.cross(inner)));
}

/// The drift term f (see the header comment). Q is evaluated at q̃ (not the guarded q̃0).
/// Evaluated with vectors only: Q x = q̃0 x + q̃_v × x, Q' x = q̃0' x + q̃_v' × x, and
/// (R̃ᵀ)'ω_d = −ω × R̃ᵀω_d (the R̃ᵀ[ω_d]x ω_d term vanishes), so
///   f = ½(Q'ω̃ − Q(I⁻¹(ω×Iω) − ω × R̃ᵀω_d + R̃ᵀω_d')).
template <typename S>
Vec3<S> attitudeDrift(const AttitudeError<S>& a, const Vec3<S>& omega, const Vec3<S>& omega_d,
                      const Vec3<S>& omega_d_dot, const Mat3<S>& inertia,
                      const Mat3<S>& inertia_inv) {
  return attitudeDriftFrom(a.q_err, a.qv_dot, a.q0_dot, a.omega_err, omega,
                           Vec3<S>(a.R_err.transpose() * omega_d), Vec3<S>(a.R_err.transpose() * omega_d_dot),
                           Vec3<S>(inertia_inv * Vec3<S>(omega.cross(inertia * omega))));
}

}  // namespace pregme
