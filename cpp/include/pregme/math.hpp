// pregme/math.hpp — small rotation helpers: skew/vee, quaternion <-> rotation matrix.
//
// Conventions: see types.hpp (Hamilton, scalar-first (w, x, y, z), R maps body to world).
// All functions are allocation-free and exception-free.
#pragma once

#include <cmath>

#include "pregme/types.hpp"

namespace pregme {

/// Skew-symmetric matrix [v]x such that [v]x u = v × u.
template <typename S>
Mat3<S> skew(const Vec3<S>& v) {
  Mat3<S> m;
  m << S(0), -v.z(), v.y(),
       v.z(), S(0), -v.x(),
       -v.y(), v.x(), S(0);
  return m;
}

/// Inverse of skew(): the vector of the skew-symmetric part of M, (M - Mᵀ)^∨ / 2.
/// For an exactly skew M this returns v with [v]x = M.
template <typename S>
Vec3<S> vee(const Mat3<S>& m) {
  return Vec3<S>(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * S(0.5);
}

/// Rotation matrix of a unit quaternion q = (w, x, y, z). q is normalised first;
/// a zero quaternion gives the identity.
template <typename S>
Mat3<S> rotationFromUnitQuat(const Vec4<S>& q);

template <typename S>
Mat3<S> rotationFromQuat(const Vec4<S>& q_in) {
  const S n = q_in.norm();
  return rotationFromUnitQuat(n > S(0) ? Vec4<S>(q_in / n) : Vec4<S>(S(1), S(0), S(0), S(0)));
}

/// The same for a quaternion already of unit norm (not normalised again).
template <typename S>
Mat3<S> rotationFromUnitQuat(const Vec4<S>& q) {
  const S w = q(0), x = q(1), y = q(2), z = q(3);
  Mat3<S> r;
  r << S(1) - S(2) * (y * y + z * z), S(2) * (x * y - w * z), S(2) * (x * z + w * y),
       S(2) * (x * y + w * z), S(1) - S(2) * (x * x + z * z), S(2) * (y * z - w * x),
       S(2) * (x * z - w * y), S(2) * (y * z + w * x), S(1) - S(2) * (x * x + y * y);
  return r;
}

/// Unit quaternion (w, x, y, z) of a rotation matrix, with w >= 0.
///
/// Robust for every rotation (Shepperd's method): it divides by the largest of the four
/// quantities 4w², 4x², 4y², 4z², never by a small w, so rotations near 180° are exact too.
template <typename S>
Vec4<S> quatFromRotation(const Mat3<S>& r) {
  const S tr = r.trace();
  Vec4<S> q;
  if (tr >= r(0, 0) && tr >= r(1, 1) && tr >= r(2, 2)) {
    const S s = std::sqrt(S(1) + tr) * S(2);  // s = 4w
    q << S(0.25) * s, (r(2, 1) - r(1, 2)) / s, (r(0, 2) - r(2, 0)) / s, (r(1, 0) - r(0, 1)) / s;
  } else if (r(0, 0) >= r(1, 1) && r(0, 0) >= r(2, 2)) {
    const S s = std::sqrt(S(1) + r(0, 0) - r(1, 1) - r(2, 2)) * S(2);  // s = 4x
    q << (r(2, 1) - r(1, 2)) / s, S(0.25) * s, (r(0, 1) + r(1, 0)) / s, (r(0, 2) + r(2, 0)) / s;
  } else if (r(1, 1) >= r(2, 2)) {
    const S s = std::sqrt(S(1) + r(1, 1) - r(0, 0) - r(2, 2)) * S(2);  // s = 4y
    q << (r(0, 2) - r(2, 0)) / s, (r(0, 1) + r(1, 0)) / s, S(0.25) * s, (r(1, 2) + r(2, 1)) / s;
  } else {
    const S s = std::sqrt(S(1) + r(2, 2) - r(0, 0) - r(1, 1)) * S(2);  // s = 4z
    q << (r(1, 0) - r(0, 1)) / s, (r(0, 2) + r(2, 0)) / s, (r(1, 2) + r(2, 1)) / s, S(0.25) * s;
  }
  if (q(0) < S(0)) q = -q;
  return q / q.norm();
}

/// Hamilton product a ⊗ b of scalar-first quaternions.
template <typename S>
Vec4<S> quatMultiply(const Vec4<S>& a, const Vec4<S>& b) {
  return Vec4<S>(a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3),
                 a(0) * b(1) + a(1) * b(0) + a(2) * b(3) - a(3) * b(2),
                 a(0) * b(2) - a(1) * b(3) + a(2) * b(0) + a(3) * b(1),
                 a(0) * b(3) + a(1) * b(2) - a(2) * b(1) + a(3) * b(0));
}

/// Rotation matrix exp([θ]x) of a rotation vector θ (axis × angle, rad), Rodrigues' formula.
template <typename S>
Mat3<S> rotationFromRotvec(const Vec3<S>& theta) {
  const S a = theta.norm();
  const Mat3<S> k = skew(theta);
  if (a < S(1e-4)) {  // series: the error of I + K + K²/2 is below a³/6
    return Mat3<S>::Identity() + k + S(0.5) * k * k;
  }
  return Mat3<S>::Identity() + (std::sin(a) / a) * k + ((S(1) - std::cos(a)) / (a * a)) * k * k;
}

/// Rotation vector (axis × angle, |angle| <= π) of a unit quaternion with q0 >= 0:
/// 2·atan2(|q_v|, q0)·q_v/|q_v|. For |q_v| < 2e-3·q0 (a rotation below 0.23°, the usual step of a
/// desired attitude between two samples) atan(x)/x = 1 − x²/3 + x⁴/5 − x⁶/7 with x = |q_v|/q0,
/// whose first omitted term x⁸/9 < 3e-23 is far below the double rounding: no atan2 call.
template <typename S>
Vec3<S> rotvecFromQuat(const Vec4<S>& q) {
  const Vec3<S> qv = q.template tail<3>();
  const S sn2 = qv.squaredNorm();
  if (sn2 < S(4e-6) * q(0) * q(0)) {
    const S x2 = sn2 / (q(0) * q(0));
    return (S(2) / q(0) * (S(1) - x2 * (S(1) / S(3) - x2 * (S(0.2) - x2 / S(7))))) * qv;
  }
  const S sn = std::sqrt(sn2);
  return (S(2) * std::atan2(sn, q(0)) / sn) * qv;
}

/// Rotation vector (axis × angle, |angle| <= π) of a rotation matrix: the inverse of
/// rotationFromRotvec(), through the robust quaternion conversion.
template <typename S>
Vec3<S> rotvecFromRotation(const Mat3<S>& r) {
  return rotvecFromQuat(Vec4<S>(quatFromRotation(r)));
}

/// e^{−k_i·t} per axis. One exponential serves the axes whose rates are equal (the presets'
/// usual case): bit-identical to three calls, at a third of the cost.
template <typename S>
Vec3<S> expDecay(const Vec3<S>& k, S t) {
  Vec3<S> r;
  r(0) = std::exp(-k(0) * t);
  r(1) = k(1) == k(0) ? r(0) : std::exp(-k(1) * t);
  r(2) = k(2) == k(0) ? r(0) : k(2) == k(1) ? r(1) : std::exp(-k(2) * t);
  return r;
}

/// True if every entry is finite (no NaN, no inf).
template <typename Derived>
bool allFinite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

}  // namespace pregme
