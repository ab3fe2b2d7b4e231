// pregme/indi.hpp — incremental nonlinear dynamic inversion (INDI) for N rotors (default quad-X): attitude/rate
// INDI inside, thrust-vector INDI for position outside, following the published forms
// (specification: reference/indi-and-linear-eso.md, section A):
//
//   * rate/attitude: Smeur, Chu & de Croon, "Adaptive incremental nonlinear dynamic inversion for
//     attitude control of micro air vehicles", JGCD 39(3):450–461, 2016 (without the adaptive G);
//     in the torque form of Tal & Karaman, "Accurate tracking of aggressive quadrotor trajectories
//     using incremental nonlinear dynamic inversion and differential flatness", IEEE TCST 2021.
//   * position: the nonlinear thrust-vector increment of Tal & Karaman (2021), with the
//     acceleration-increment bounds of Smeur, de Croon & Chu, "Cascaded incremental nonlinear
//     dynamic inversion for MAV disturbance rejection", Control Eng. Practice 73:79–90, 2018.
//
// Each update() (period T_s = dt):
//   1. Ω_f = H[Ω], Ω̇_f = (Ω_f,k − Ω_f,k−1)/T_s; a_f = H[R f_B + g e3]; τ_f = H[−(T_a/m) R e3].
//   2. Outer: v_sp = K_p(p_sp − p) + v_ff (limited), a_c = K_v(v_sp − v) + a_ff,
//      τ_c = τ_f + clamp(a_c − a_f), T_c = m‖τ_c‖, desired body z = −τ_c/‖τ_c‖ (tilt-limited),
//      attitude setpoint from body z and ψ_sp (PX4's bodyzToAttitude).
//   3. Inner: e = 2·Im(q⁻¹ ⊗ q_sp) (canonical), Ω_ref = (K_η/K_Ω)∘e (limited),
//      ν = K_Ω∘(Ω_ref − Ω) on the raw gyro (no filter delay in the feedback path).
//   4. Increment: Δu = B⁻¹[J(ν − Ω̇_f); T_c − Σu_f], B = [torque per rotor thrust; 1 … 1] (4×N;
//      N > 4: B⁻¹ is the minimum-norm right inverse B⁺ = Bᵀ(BBᵀ)⁻¹, as in allocation.hpp).
//      If u_f + Δu leaves the thrust limits, the yaw part of Δu is scaled down first (yaw is
//      sacrificed before roll, pitch and thrust), then the command is clipped.
//   5. The clipped command drives the first-order actuator model u_a ← u_a + α(u_c − u_a),
//      α = 1 − e^{−T_s/τ_m}, and u_f = H[u_a] for the next step: the same H as Ω̇_f and a_f
//      (the synchronisation that makes filter delay cancel from the reference path).
//
// Choices: the control input is the rotor thrust in N, so the effectiveness B is constant;
// no rotor-speed feedback (the actuator state comes from the model with the vehicle's nominal
// τ_m); no G2 (spin-up reaction) term because the rotor inertia is not part of the vehicle
// description; no adaptive G; H is one 2nd-order Butterworth (bilinear, pre-warped) used for
// every fed-back signal; position and attitude loops run at every call on the newest held
// samples. Non-finite inputs hold the previous command and set status.input_invalid.
//
// Sensor validity (IndiInput::position_valid, position_age, imu_valid; defaults "valid"):
//  * position stale: !position_valid, or position_age (s since the position sample was taken) not
//    in [0, max_position_age]. Step 2 (the outer loop) does not run: the last attitude setpoint
//    q_sp and collective T_c are held (after reset: the reset attitude and the reset collective),
//    status.position_stale is set. The inner loop and every filter go on (they are fed by the IMU
//    and the actuator model, not by the position). The outer loop has no integrator, so it resumes
//    at the next non-stale call on the current measurements.
//  * IMU invalid: !imu_valid. The previous rotor command is held and the actuator model advances
//    towards it (the rotors do), but no filter is fed (H[Ω], H[a], H[τ], H[u] keep their state),
//    status.imu_invalid is set. At the first valid call afterwards the four filters restart at
//    steady state on that sample and the actuator state (Ω̇_f = 0 on it): no increment computed
//    from a derivative across the outage.
//  Non-finite numbers in a part flagged stale/invalid are never read.
//
// Conventions: world NED, body FRD, Hamilton scalar-first q_WB (pregme/types.hpp); SI units.
// Templated on the scalar, no heap, no exceptions.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "pregme/allocation.hpp"  // defaultRotorSpin
#include "pregme/math.hpp"
#include "pregme/px4/attitude_control.hpp"
#include "pregme/px4/filters.hpp"
#include "pregme/px4/position_control.hpp"
#include "pregme/types.hpp"

namespace pregme {

/// Every parameter but the rotor layout.
template <typename S>
struct IndiParamsBase {
  // Vehicle (nominal).
  S mass{S(7.93)};                                   ///< total mass [kg]
  Mat3<S> inertia{Mat3<S>::Identity() * S(0.2)};     ///< [kg·m²], FRD
  S yaw_moment_coeff{S(0.025)};                      ///< drag torque / thrust [m]
  S thrust_min{S(0)}, thrust_max{S(40)};             ///< per rotor [N]
  S motor_time_constant{S(0.05)};                    ///< τ_m [s]
  S gravity{S(9.81)};                                ///< [m/s²]
  // Filter and gains (acceleration units, independent of m and J).
  S filter_cutoff_hz{S(10)};                         ///< H cutoff [Hz]
  Vec3<S> k_att{S(39), S(39), S(10)};                ///< K_η [rad/s² per rad]
  Vec3<S> k_rate{S(10), S(10), S(5)};                ///< K_Ω [1/s]
  Vec3<S> k_pos{S(0.83), S(0.83), S(1.0)};           ///< K_p [1/s]
  Vec3<S> k_vel{S(2.7), S(2.7), S(3.0)};             ///< K_v [1/s]
  S rate_max{S(3.5)};                                ///< |Ω_ref| limit per axis [rad/s]
  S vel_max_xy{S(3)}, vel_max_z{S(2)};               ///< velocity setpoint limits [m/s]
  S acc_incr_max_xy{S(6)}, acc_incr_max_z{S(9)};     ///< |a_c − a_f| bounds [m/s²]
  S tilt_max{S(35.0 * M_PI / 180.0)};                ///< [rad]
  S max_position_age{S(0.1)};                        ///< older position samples are stale [s], > 0
};

template <typename S, int N = kNumRotors>
struct IndiParams : IndiParamsBase<S> {
  Eigen::Matrix<S, N, 3> rotor_pos{Eigen::Matrix<S, N, 3>::Zero()};  ///< FRD [m], rotor order (rows)
  VecN<S, N> rotor_spin{defaultRotorSpin<S, N>()};   ///< +1 CCW seen from above
};

template <typename S>
struct IndiInput {
  Vec3<S> pos{Vec3<S>::Zero()}, vel{Vec3<S>::Zero()};  ///< NED [m, m/s]
  Vec4<S> q{S(1), S(0), S(0), S(0)};                   ///< q_WB
  Vec3<S> gyro{Vec3<S>::Zero()};                       ///< [rad/s], FRD
  Vec3<S> accel{Vec3<S>::Zero()};                      ///< specific force, FRD [m/s²]
  Vec3<S> pos_sp{Vec3<S>::Zero()}, vel_sp{Vec3<S>::Zero()}, acc_sp{Vec3<S>::Zero()};
  S yaw_sp{S(0)};
  bool position_valid{true};                           ///< pos/vel usable (false: stale, not read)
  S position_age{S(0)};                                ///< s since the position sample was taken
  bool imu_valid{true};                                ///< q, gyro, accel usable (false: not read)
};

template <typename S, int N = kNumRotors>
struct IndiStatus {
  VecN<S, N> rotor_thrust{VecN<S, N>::Zero()};  ///< clipped command u_c [N]
  VecN<S, N> u_filtered{VecN<S, N>::Zero()};    ///< u_f [N]
  VecN<S, N> u_actuator{VecN<S, N>::Zero()};    ///< actuator-model state u_a [N]
  Vec3<S> torque{Vec3<S>::Zero()};        ///< torque of u_c [N·m]
  S thrust{S(0)};                         ///< collective of u_c [N]
  Vec3<S> omega_dot_f{Vec3<S>::Zero()};   ///< [rad/s²]
  Vec3<S> accel_f{Vec3<S>::Zero()};       ///< filtered acceleration, NED [m/s²]
  Vec3<S> nu{Vec3<S>::Zero()};            ///< virtual angular acceleration [rad/s²]
  Vec4<S> q_sp{S(1), S(0), S(0), S(0)};
  S thrust_sp{S(0)};                      ///< T_c [N]
  S yaw_scale{S(1)};                      ///< fraction of the yaw increment kept (1 = all)
  bool saturated{false};
  bool input_invalid{false};
  bool position_stale{false};             ///< this call: outer loop frozen, q_sp and T_c held
  bool imu_invalid{false};                ///< this call: command held, filters not fed
};

template <typename S, int N = kNumRotors>
class Indi {
 public:
  using Params = IndiParams<S, N>;
  using Effectiveness = Eigen::Matrix<S, 4, N>;
  static constexpr int kRotors = N;

  explicit Indi(const IndiParams<S, N>& p = {}) { setParams(p); }

  /// Returns false when the layout cannot produce roll, pitch, yaw and thrust independently
  /// (rank B < 4) or a number is not finite: effectivenessOk() is then false and update() holds
  /// the reset command (input_invalid), never a NaN.
  bool setParams(const IndiParams<S, N>& p) {
    p_ = p;
    // B: rows 0–2 body torque per rotor thrust (r_i × (−F e3) + spin κ F e3), row 3 collective.
    for (int i = 0; i < N; ++i) {
      const Vec3<S> r = p.rotor_pos.row(i).transpose();
      const Vec3<S> m = r.cross(Vec3<S>(S(0), S(0), S(-1))) + Vec3<S>(S(0), S(0), p.rotor_spin(i) * p.yaw_moment_coeff);
      effectiveness_.template block<3, 1>(0, i) = m;
      effectiveness_(3, i) = S(1);
    }
    // B⁻¹ for N = 4 (as before N rotors, bit for bit); the minimum-norm right inverse
    // B⁺ = Bᵀ(BBᵀ)⁻¹ otherwise (allocation.hpp). Rank test: allocation.hpp's thresholds.
    S det = S(0);
    if constexpr (N == 4) {
      b_inv_ = effectiveness_.inverse();
      det = effectiveness_.determinant();
      effectiveness_ok_ = std::abs(det) > S(1e-9);
    } else {
      const Mat4<S> bbt = effectiveness_ * effectiveness_.transpose();
      det = bbt.determinant();
      effectiveness_ok_ = std::abs(det) > S(1e-18);
      b_inv_ = effectiveness_.transpose() * bbt.inverse();
    }
    effectiveness_ok_ = effectiveness_ok_ && b_inv_.allFinite();
    designFilters(S(500));
    return effectiveness_ok_;
  }
  const IndiParams<S, N>& params() const { return p_; }
  const Effectiveness& effectiveness() const { return effectiveness_; }
  bool effectivenessOk() const { return effectiveness_ok_; }

  /// Start from rest at the first measurement with every rotor at `rotor_thrust0` [N].
  void reset(const IndiInput<S>& in, const VecN<S, N>& rotor_thrust0) {
    const Mat3<S> r = rotationFromQuat(in.q);
    const Vec3<S> w = in.gyro.allFinite() ? in.gyro : Vec3<S>::Zero();
    omega_lpf_.reset(w);
    omega_f_prev_ = w;
    u_a_ = rotor_thrust0;
    u_lpf_.reset(u_a_);
    u_c_ = u_a_;
    const Vec3<S> a0 = r * in.accel + Vec3<S>(S(0), S(0), p_.gravity);
    acc_lpf_.reset(a0.allFinite() ? a0 : Vec3<S>::Zero());
    tau_lpf_.reset(thrustVector(u_a_.sum(), r));
    st_ = {};
    st_.rotor_thrust = st_.u_filtered = st_.u_actuator = u_a_;
    st_.q_sp = in.q;
    q_sp_held_ = in.q;
    thrust_c_held_ = u_a_.sum();
    imu_resume_ = false;
    initialised_ = true;
  }

  const IndiStatus<S, N>& update(const IndiInput<S>& in, S dt) {
    if (!(dt > S(0)) || !std::isfinite(dt)) dt = S(1) / omega_lpf_.sampleRate();
    if (std::abs(S(1) / dt - omega_lpf_.sampleRate()) > S(0.1) * omega_lpf_.sampleRate()) designFilters(S(1) / dt);
    const bool pos_stale = !in.position_valid || !(in.position_age >= S(0)) ||
                           !(in.position_age <= p_.max_position_age);
    const bool imu_bad = !in.imu_valid;
    st_.position_stale = pos_stale;
    st_.imu_invalid = imu_bad;
    const bool pos_ok = pos_stale || (in.pos.allFinite() && in.vel.allFinite());
    const bool imu_ok = imu_bad || (in.q.allFinite() && in.q.norm() > S(0.5) && in.gyro.allFinite() &&
                                    in.accel.allFinite());
    st_.input_invalid = !(effectiveness_ok_ && pos_ok && imu_ok && in.pos_sp.allFinite() && in.vel_sp.allFinite() &&
                          in.acc_sp.allFinite() && std::isfinite(in.yaw_sp));
    if (st_.input_invalid) return st_;  // hold the previous command
    if (imu_bad) {
      // Hold u_c; the rotors (and so the actuator model) follow it; the filters wait.
      u_a_ += (S(1) - std::exp(-dt / p_.motor_time_constant)) * (u_c_ - u_a_);
      st_.u_actuator = u_a_;
      imu_resume_ = true;
      return st_;
    }
    const Mat3<S> r = rotationFromQuat(in.q);
    const Vec4<S> q = in.q / in.q.norm();
    if (imu_resume_) {
      // Filters restart at steady state on this sample (Ω̇_f = 0), u_f = the actuator state.
      omega_lpf_.reset(in.gyro);
      omega_f_prev_ = in.gyro;
      acc_lpf_.reset(Vec3<S>(r * in.accel + Vec3<S>(S(0), S(0), p_.gravity)));
      tau_lpf_.reset(thrustVector(u_a_.sum(), r));
      u_lpf_.reset(u_a_);
      imu_resume_ = false;
    }

    // 1. Filters (all the same H).
    const Vec3<S> omega_f = omega_lpf_.apply(in.gyro);
    const Vec3<S> omega_dot_f = (omega_f - omega_f_prev_) / dt;
    omega_f_prev_ = omega_f;
    const Vec3<S> acc_f = acc_lpf_.apply(Vec3<S>(r * in.accel + Vec3<S>(S(0), S(0), p_.gravity)));
    const Vec3<S> tau_f = tau_lpf_.apply(thrustVector(u_a_.sum(), r));
    const VecN<S, N> u_f = u_lpf_.output();

    // 2. Outer loop: thrust-vector increment (held while the position is stale).
    Vec4<S> q_sp = q_sp_held_;
    S thrust_c = thrust_c_held_;
    if (!pos_stale) {
      Vec3<S> v_sp = p_.k_pos.cwiseProduct(in.pos_sp - in.pos) + in.vel_sp;
      const S vxy = v_sp.template head<2>().norm();
      if (vxy > p_.vel_max_xy) v_sp.template head<2>() *= p_.vel_max_xy / vxy;
      v_sp(2) = std::clamp(v_sp(2), -p_.vel_max_z, p_.vel_max_z);
      const Vec3<S> a_c = p_.k_vel.cwiseProduct(v_sp - in.vel) + in.acc_sp;
      Vec3<S> da = a_c - acc_f;
      da(0) = std::clamp(da(0), -p_.acc_incr_max_xy, p_.acc_incr_max_xy);
      da(1) = std::clamp(da(1), -p_.acc_incr_max_xy, p_.acc_incr_max_xy);
      da(2) = std::clamp(da(2), -p_.acc_incr_max_z, p_.acc_incr_max_z);
      const Vec3<S> tau_c = tau_f + da;  // desired specific thrust, NED
      Vec3<S> body_z = tau_c.norm() > S(1e-6) ? Vec3<S>(-tau_c / tau_c.norm()) : Vec3<S>(S(0), S(0), S(1));
      px4::limitTilt<S>(body_z, Vec3<S>(S(0), S(0), S(1)), p_.tilt_max);
      thrust_c = std::clamp(p_.mass * tau_c.norm(), S(N) * p_.thrust_min, S(N) * p_.thrust_max);
      q_sp = quatFromRotation<S>(px4::bodyzToAttitude<S>(body_z, in.yaw_sp));
    }

    // 3. Inner loop: attitude -> rate reference -> virtual angular acceleration.
    const Vec4<S> qe = px4::quatCanonical(Vec4<S>(quatMultiply(px4::quatConjugate(q), q_sp)));
    const Vec3<S> e = S(2) * qe.template tail<3>();
    Vec3<S> omega_ref = p_.k_att.cwiseQuotient(p_.k_rate).cwiseProduct(e);
    for (int k = 0; k < 3; ++k) omega_ref(k) = std::clamp(omega_ref(k), -p_.rate_max, p_.rate_max);
    const Vec3<S> nu = p_.k_rate.cwiseProduct(omega_ref - in.gyro);

    // 4. Increment and allocation, yaw sacrificed first.
    const Vec3<S> dmu = p_.inertia * (nu - omega_dot_f);
    Vec4<S> v_rpt(dmu(0), dmu(1), S(0), thrust_c - u_f.sum());
    const VecN<S, N> du_rpt = b_inv_ * v_rpt;
    const VecN<S, N> du_yaw = b_inv_.col(2) * dmu(2);
    const VecN<S, N> base = u_f + du_rpt;
    S yaw_scale = S(1);
    for (int i = 0; i < N; ++i) {
      const S full = base(i) + du_yaw(i);
      if (full > p_.thrust_max && du_yaw(i) > S(0)) {
        yaw_scale = std::min(yaw_scale, std::max(S(0), (p_.thrust_max - base(i)) / du_yaw(i)));
      } else if (full < p_.thrust_min && du_yaw(i) < S(0)) {
        yaw_scale = std::min(yaw_scale, std::max(S(0), (p_.thrust_min - base(i)) / du_yaw(i)));
      }
    }
    VecN<S, N> u_c = base + yaw_scale * du_yaw;
    bool saturated = yaw_scale < S(1);
    for (int i = 0; i < N; ++i) {
      const S clipped = std::clamp(u_c(i), p_.thrust_min, p_.thrust_max);
      saturated = saturated || clipped != u_c(i);
      u_c(i) = clipped;
    }

    if (!u_c.allFinite()) {  // finite but extreme input (a setpoint of 1e308 m) overflowed to NaN
      st_.input_invalid = true;
      return st_;  // hold the previous command; the actuator model and filters of u keep their state
    }

    // 5. Actuator model with the clipped command, then the same H.
    const S alpha = S(1) - std::exp(-dt / p_.motor_time_constant);
    u_a_ += alpha * (u_c - u_a_);
    u_lpf_.apply(u_a_);
    u_c_ = u_c;
    q_sp_held_ = q_sp;
    thrust_c_held_ = thrust_c;

    const Vec4<S> wrench = effectiveness_ * u_c;
    st_.rotor_thrust = u_c;
    st_.u_filtered = u_f;
    st_.u_actuator = u_a_;
    st_.torque = wrench.template head<3>();
    st_.thrust = wrench(3);
    st_.omega_dot_f = omega_dot_f;
    st_.accel_f = acc_f;
    st_.nu = nu;
    st_.q_sp = q_sp;
    st_.thrust_sp = thrust_c;
    st_.yaw_scale = yaw_scale;
    st_.saturated = saturated;
    return st_;
  }

  const IndiStatus<S, N>& status() const { return st_; }

 private:
  /// Specific thrust vector −(T/m) R e3 in NED for collective T [N].
  Vec3<S> thrustVector(S thrust, const Mat3<S>& r) const { return -(thrust / p_.mass) * r.col(2); }

  void designFilters(S fs) {
    omega_lpf_.design(fs, p_.filter_cutoff_hz);
    acc_lpf_.design(fs, p_.filter_cutoff_hz);
    tau_lpf_.design(fs, p_.filter_cutoff_hz);
    u_lpf_.design(fs, p_.filter_cutoff_hz);
  }

  IndiParams<S, N> p_;
  Effectiveness effectiveness_{Effectiveness::Zero()};
  Eigen::Matrix<S, N, 4> b_inv_{Eigen::Matrix<S, N, 4>::Zero()};
  bool effectiveness_ok_{false};
  px4::LowPass2p<S, 3> omega_lpf_, acc_lpf_, tau_lpf_;
  px4::LowPass2p<S, N> u_lpf_;
  Vec3<S> omega_f_prev_{Vec3<S>::Zero()};
  VecN<S, N> u_a_{VecN<S, N>::Zero()}, u_c_{VecN<S, N>::Zero()};
  IndiStatus<S, N> st_;
  Vec4<S> q_sp_held_{S(1), S(0), S(0), S(0)};  // last outer-loop output, held while the position is stale
  S thrust_c_held_{S(0)};
  bool imu_resume_{false};                      // the filters missed samples: restart them
  bool initialised_{false};
};

}  // namespace pregme
