// pregme/flight/com.hpp — the arm's centre of mass from its measured joint angles, and the
// flight code's centre-of-mass feedforwards (reference/pregme-public-flight-code.md §1 "CoM term",
// §2 "Law"; neither is in the paper).
//
// Arm model: a serial chain of n_joints links (0..kMaxArmJoints; 0: no arm, the tool alone on the
// mount) hanging from the base. The arm's base frame A sits at mount_pos_B
// (FRD, m, from the base's centre of mass) with orientation mount_R_B (A → FRD). Link j (0..n−1) is
// attached to its parent (A for j = 0) by a revolute joint whose frame, at zero angle, is
// (origin_pos[j], origin_R[j]) in the parent frame; angle q_j turns it about axis[j] (joint frame):
//   R_parent_j = origin_R[j] · Rot(axis[j], q_j),   p_parent_j = origin_pos[j].
// Each body has a mass and a centre of mass in its own frame; the tool (gripper) is rigid on the
// last link. The first moment of mass about the base's centre of mass is
//   M = Σ_bodies m_b r_b   (FRD, kg·m),  and  p_C = M / m_tot
// is the offset of the whole vehicle's centre of mass (m_tot = base + arm + tool) from the base's.
// Feedforwards (g = 9.8066, the flight code's constant):
//   Δω_c = I⁻¹ (m_tot p_C × Rᵀ(0, 0, g)),   Δv_c = −R (ω × (ω × p_C)),
// both 0 when |p_C| < 1e-6 m or m_tot < 0.1 kg.
#pragma once

#include <cmath>

#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme::flight {

/// The arm's joint angles, rad; only the first ArmModel::n_joints entries are read.
template <typename S>
using JointVector = Eigen::Matrix<S, kMaxArmJoints, 1>;

template <typename S>
struct ArmModel {
  int n_joints = 0;                              ///< links in the chain, 0..kMaxArmJoints
  Vec3<S> mount_pos_B = Vec3<S>::Zero();
  Mat3<S> mount_R_B = Mat3<S>::Identity();
  S base_mass = S(0);                            ///< arm base plate (fixed to the mount), kg
  Vec3<S> base_com = Vec3<S>::Zero();            ///< in frame A, m
  Vec3<S> origin_pos[kMaxArmJoints];                ///< joint origins in the parent frame, m
  Mat3<S> origin_R[kMaxArmJoints];                  ///< joint frames at zero angle in the parent frame
  Vec3<S> axis[kMaxArmJoints];                      ///< unit joint axes, joint frame
  S mass[kMaxArmJoints] = {};                       ///< link masses, kg
  Vec3<S> com[kMaxArmJoints];                       ///< link centres of mass, link frame, m
  S tool_mass = S(0);                            ///< rigid on the last link (gripper), kg
  Vec3<S> tool_com = Vec3<S>::Zero();            ///< in the last link's frame, m
  S total_mass = S(0);                           ///< m_tot: base + arm + tool, kg

  ArmModel() {
    for (int j = 0; j < kMaxArmJoints; ++j) {
      origin_pos[j].setZero();
      origin_R[j].setIdentity();
      axis[j] = Vec3<S>::UnitZ();
      com[j].setZero();
    }
  }

  /// First moment of mass M = Σ m_b r_b about the base's centre of mass, FRD, kg·m.
  Vec3<S> firstMoment(const JointVector<S>& q) const {
    Mat3<S> R = mount_R_B;
    Vec3<S> p = mount_pos_B;
    Vec3<S> m = base_mass * (p + R * base_com);
    const int n = n_joints < 0 ? 0 : (n_joints > kMaxArmJoints ? kMaxArmJoints : n_joints);
    for (int j = 0; j < n; ++j) {
      p = p + R * origin_pos[j];
      R = R * origin_R[j] * rotationFromRotvec<S>(Vec3<S>(axis[j] * q(j)));
      m += mass[j] * (p + R * com[j]);
    }
    m += tool_mass * (p + R * tool_com);
    return m;
  }

  /// p_C: the vehicle's centre of mass relative to the base's, FRD, m (0 if total_mass <= 0).
  Vec3<S> comOffset(const JointVector<S>& q) const {
    if (!(total_mass > S(0))) return Vec3<S>::Zero();
    return firstMoment(q) / total_mass;
  }
};

/// Δω_c (rad/s², FRD) from p_C (m, FRD), m_tot, R (body → NED) and I⁻¹.
template <typename S>
Vec3<S> comRateFeedforward(const Vec3<S>& p_C, S m_tot, const Mat3<S>& R, const Mat3<S>& I_inv) {
  if (p_C.norm() < S(1e-6) || m_tot < S(0.1)) return Vec3<S>::Zero();
  const Vec3<S> g_B = R.transpose() * Vec3<S>(S(0), S(0), S(9.8066));
  return I_inv * (m_tot * p_C).cross(g_B);
}

/// Δv_c (m/s², NED) from p_C (m, FRD), ω (rad/s, FRD) and R.
template <typename S>
Vec3<S> comVelocityFeedforward(const Vec3<S>& p_C, S m_tot, const Vec3<S>& omega, const Mat3<S>& R) {
  if (p_C.norm() < S(1e-6) || m_tot < S(0.1)) return Vec3<S>::Zero();
  return -(R * omega.cross(omega.cross(p_C)));
}

}  // namespace pregme::flight
