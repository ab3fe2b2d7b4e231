// pregme/flight/controller.hpp — "pregme-flight": PreGME as the public PX4 implementation flies it
// (reference/pregme-public-flight-code.md), built from the core's pieces where the mathematics is
// the same (gain function: eso.hpp; preset trajectory: envelope.hpp; attitude error, kinematics and
// drift: attitude.hpp; tilt limit, body-z attitude and quad-X mixer: px4/) and flight/*.hpp for what
// differs. Conventions: types.hpp (NED/FRD, Hamilton scalar-first q_WB), SI units unless stated.
//
// One call per attitude tick: update(state, setpoint, joints, dt, position_tick).
// Position cycle (position_tick, dt_p = time since the previous one, clamped to [0.002, 0.04] s):
//   e = p − p_d, ė = v − v_d (a_d is NOT used), weighted preset k·β (flight/preset.hpp),
//   z = e − kβ, ż = ė − kβ', s = ż + Λ_p z,
//   Δ_inj = Δ̂ + Δv_c of the PREVIOUS cycle's observer (one-step delay), through the protected
//           injection if enabled (flight/injection.hpp), else raw,
//   a_cmd = −(K_p s + Λ_p ż − kβ'' + Δ_inj)          (m/s², no mass factor, gravity excluded;
//           + a_d only with accel_feedforward, an ablation towards the paper),
//   cascade ESO update with p and u = a_cmd + Δv_c   (flight/observers.hpp),
//   thr = hoverThrustMapping(a_cmd)                   (flight/thrust.hpp),
//   thr_z slewed by at most thrust_z_slew·dt_p from the previous cycle's (the module: 10/s in
//   flight), then |thr_xy| limited again (thrust.hpp's vertical priority),
//   R_d = bodyzToAttitude(−thr, ψ_d) (PX4's), T_n = ‖thr‖ ∈ [0, 1].
// Attitude cycle (every call, dt clamped to [0.0002, 0.02] s):
//   q̃ from R̃ = R_dᵀR (q̃0 >= 0 when flip_quaternion, else the sign of q_d⁻¹⊗q is kept);
//   |q̃0| < 1e-3: zero torque, observer and preset reset (flag kSmallQ0);
//   ω_r = clamp((Rᵀe3) ψ̇_d, ±rate_max) (yaw-rate feedforward only, ω_r' = 0), ω_e = ω − ω_r;
//   weighted preset on (q̃_v, q̃_v'), c = |b|/0.1 + eps, restart when q_d's vector part steps;
//   τ = 2 I Q⁻¹(−f − ½Q(δ̂ + Δω_c) + kβ'' − Λ_q ż − K_q s),  f = ½Q'ω_e − ½Q I⁻¹(ω×Iω)
//     (= the paper's law with ω_d = 0 in f; I is the preset's static inertia);
//   rate ESO update with u = I⁻¹(τ − ω×Iω) + Δω_c (this cycle's unsaturated τ; δ̂ used next cycle);
//   τ_n = clamp(τ / tau_coe, ±1) → PX4's mixer for the N rotors (px4/mixer.hpp: the quad_x table
//   for a quad X) with T_n → rotor thrust = thrust_max_N · o.
// eso_height_gate (the v1.13 port): both observers run only while p_z < eso_gate_z (NED, i.e.
// more than 1 m above the origin); below they are reset and their estimates are 0.
// Invalid input (NaN/inf, dt <= 0, before reset): nothing changes, the previous command is returned.
//
// Sensor validity (FlightHealth, the optional last argument of update(); default "valid"; not in
// the flight code, which has no such input):
//  * position stale: !position_valid, or position_age (s since the position sample was taken) not
//    in [0, max_position_age]. No position cycle runs (position_tick is ignored): the cascade ESO
//    and the position preset are frozen, R_d and T_n from the last cycle are held,
//    kFlightPositionStale is set. At the first position tick with a valid sample afterwards the
//    ESO is re-based: ξ1 is moved by the position change since its last cycle, so the cycle gives
//    the v̂ and Δ̂ it would have given had the position not moved over the outage (no jump), and
//    its step is the last normal cycle's (not the outage's length, clamped).
//  * IMU invalid: !imu_valid. Nothing runs (both cycles, both observers, both presets frozen), the
//    previous command is returned, kFlightImuInvalid is set (kFlightPositionStale too if stale). At
//    the next call with valid IMU data the rate ESO is re-based the same way (ξ moved by the rate
//    change since its last update), and the next position cycle as after a stale position.
//  Stale/invalid parts are replaced by the last valid ones before the finiteness check: a NaN in
//  a part flagged stale is not an invalid input.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdint>

#include "pregme/attitude.hpp"
#include "pregme/flight/com.hpp"
#include "pregme/flight/injection.hpp"
#include "pregme/flight/observers.hpp"
#include "pregme/flight/preset.hpp"
#include "pregme/flight/thrust.hpp"
#include "pregme/math.hpp"
#include "pregme/px4/mixer.hpp"
#include "pregme/px4/position_control.hpp"
#include "pregme/types.hpp"

namespace pregme::flight {

enum FlightFlag : std::uint32_t {
  kFlightOk = 0,
  kFlightInvalidInput = 1u << 0,   ///< NaN/inf or dt <= 0: update skipped, command held
  kFlightNotReset = 1u << 1,       ///< update() before reset()
  kFlightSmallQ0 = 1u << 2,        ///< |q̃0| < 1e-3: zero torque, attitude observer/preset reset
  kFlightEsoGated = 1u << 3,       ///< height gate: observers off
  kFlightTorqueClipped = 1u << 4,  ///< some |τ/tau_coe| > 1
  kFlightMixerSaturated = 1u << 5, ///< the mixer reduced roll, pitch, yaw or thrust
  // Same bit positions as the PreGME core's kPositionStale / kAttitudeStale (controller.hpp).
  kFlightPositionStale = 1u << 10, ///< position stale/invalid: position cycle frozen, R_d and T_n held
  kFlightImuInvalid = 1u << 11,    ///< attitude/rate invalid: nothing runs, command held
};

/// Which measurements are usable at one update() (FlightController::update's last argument).
template <typename S>
struct FlightHealth {
  bool position_valid = true;  ///< motion-capture position (and the velocity from it) usable
  S position_age = S(0);       ///< s since the position sample was taken, >= 0
  bool imu_valid = true;       ///< attitude and gyro rate usable
};

/// Every parameter but the rotor layout.
template <typename S>
struct FlightParamsBase {
  // Position loop.
  Vec3<S> Lambda_p = Vec3<S>(S(2), S(2), S(3));   ///< 1/s, > 0
  Vec3<S> K_p = Vec3<S>(S(3), S(3), S(6));        ///< 1/s, > 0
  Vec3<S> L1 = Vec3<S>::Constant(S(0.01));        ///< stage-1 gain, >= 0
  Vec3<S> L2 = Vec3<S>(S(0.008), S(0.01), S(0.01));  ///< stage-2 gain, >= 0
  FlightEsoShape<S> eso_p{};
  WeightedPresetParams<S> preset_p{};              ///< c_div = 2
  bool injection_protection = false;
  InjectionParams<S> injection{};
  ThrustParams<S> thrust{};
  // Attitude loop.
  Mat3<S> inertia = Vec3<S>(S(0.21), S(0.21), S(0.40)).asDiagonal();  ///< static I, kg·m², SPD
  Vec3<S> Lambda_q = Vec3<S>(S(23), S(23), S(20));
  Vec3<S> K_q = Vec3<S>(S(18), S(18), S(14));
  Vec3<S> L_w = Vec3<S>(S(0.2), S(0.2), S(0.5));
  FlightEsoShape<S> eso_w{};
  S delta_w_max = S(20);                           ///< δ̂ clamp, rad/s²
  WeightedPresetParams<S> preset_q{};              ///< c_div = 0.1, restart_all_axes
  S tau_coe = S(38);                               ///< N·m per unit normalised torque, > 0
  Vec3<S> rate_max = Vec3<S>(S(220), S(220), S(200)) * S(M_PI / 180.0);  ///< ω_r clamp, rad/s
  bool flip_quaternion = false;
  // Both loops.
  bool com_feedforward = false;
  ArmModel<S> arm{};
  bool eso_height_gate = true;
  S eso_gate_z = S(-1);                            ///< m, NED
  bool eso_compensation = true;                    ///< false: estimates never reach the laws (ablation)
  bool accel_feedforward = false;                  ///< true: a_cmd += a_d (the paper's p_d''; not in the code)
  S thrust_max_N = S(20);                          ///< per-rotor thrust at motor value 1, N, > 0
  S thrust_z_slew = S(0);                          ///< max |Δthr_z| per s in flight, 1/s, >= 0 (0: none)
  S max_position_age = S(0.1);                     ///< older position samples are stale, s, > 0

  FlightParamsBase() {
    preset_p.c_div = S(2);
    preset_q.c_div = S(0.1);
    preset_q.restart_all_axes = true;
  }

  bool valid() const {
    auto pos3 = [](const Vec3<S>& v) { return v.allFinite() && (v.array() > S(0)).all(); };
    auto nonneg3 = [](const Vec3<S>& v) { return v.allFinite() && (v.array() >= S(0)).all(); };
    auto preset_ok = [&](const WeightedPresetParams<S>& p) {
      return pos3(p.l) && std::isfinite(p.w) && std::isfinite(p.k) && p.eps > S(0) && p.c_div > S(0);
    };
    auto shape_ok = [](const FlightEsoShape<S>& s) {
      return std::isfinite(s.c1) && std::isfinite(s.c2) && std::isfinite(s.eps) && s.c1 > S(0) &&
             s.c2 >= S(0) && s.eps > S(0) && s.e_max > S(0);
    };
    const bool inertia_ok = inertia.allFinite() && inertia(0, 0) > S(0) && inertia(1, 1) > S(0) &&
                            inertia(2, 2) > S(0) && inertia.determinant() > S(0);
    return pos3(Lambda_p) && pos3(K_p) && nonneg3(L1) && nonneg3(L2) && shape_ok(eso_p) &&
           preset_ok(preset_p) && pos3(injection.limit) && injection.cutoff_hz > S(0) &&
           injection.dead_zone >= S(0) && thrust.hover > S(0) && thrust.hover < S(1) &&
           thrust.thr_min >= S(0) && thrust.thr_max > thrust.thr_min && thrust.thr_max <= S(1) &&
           thrust.tilt_max > S(0) && thrust.tilt_max < S(M_PI / 2) && inertia_ok &&
           pos3(Lambda_q) && pos3(K_q) && nonneg3(L_w) && shape_ok(eso_w) && delta_w_max > S(0) &&
           preset_ok(preset_q) && std::isfinite(tau_coe) && tau_coe > S(0) && pos3(rate_max) &&
           std::isfinite(eso_gate_z) && std::isfinite(thrust_max_N) && thrust_max_N > S(0) &&
           std::isfinite(max_position_age) && max_position_age > S(0) && std::isfinite(thrust_z_slew) &&
           thrust_z_slew >= S(0);
  }
};

/// N: rotor count; rotor_pos/rotor_spin give the mixer's scales (px4/mixer.hpp multirotorScales),
/// the N = 4 default is a quad X in PX4 order, other N must set them.
template <typename S, int N = kNumRotors>
struct FlightParams : FlightParamsBase<S> {
  Eigen::Matrix<S, N, 3> rotor_pos = px4::defaultRotorPos<S, N>();  ///< FRD, m, rows
  VecN<S, N> rotor_spin = defaultRotorSpin<S, N>();                  ///< +1 CCW from above
};

template <typename S>
struct FlightState {
  Vec3<S> p_W = Vec3<S>::Zero();
  Vec3<S> v_W = Vec3<S>::Zero();
  Vec4<S> q_WB = Vec4<S>(S(1), S(0), S(0), S(0));
  Vec3<S> omega_B = Vec3<S>::Zero();
  JointVector<S> joint_pos = JointVector<S>::Zero();  ///< rad, the first arm.n_joints entries read
};

template <typename S>
struct FlightSetpoint {
  Vec3<S> p_W = Vec3<S>::Zero();
  Vec3<S> v_W = Vec3<S>::Zero();
  Vec3<S> a_W = Vec3<S>::Zero();  ///< a_d, m/s² (used only with accel_feedforward)
  S yaw = S(0);       ///< ψ_d, rad
  S yaw_rate = S(0);  ///< ψ̇_d, rad/s
};

template <typename S, int N = kNumRotors>
struct FlightOutput {
  VecN<S, N> motor = VecN<S, N>::Zero();          ///< mixer outputs o_i ∈ [0, 1], rotor order
  VecN<S, N> rotor_thrust = VecN<S, N>::Zero();   ///< thrust_max_N · o_i, N (a linear ESC; else map `motor`)
  Vec3<S> torque_norm = Vec3<S>::Zero();    ///< τ_n ∈ [−1, 1]
  S thrust_norm = S(0);                     ///< T_n ∈ [0, 1]
};

template <typename S>
struct FlightDiagnostics {
  Vec3<S> e_p = Vec3<S>::Zero(), k_beta_p = Vec3<S>::Zero(), s_p = Vec3<S>::Zero();
  Vec3<S> a_cmd = Vec3<S>::Zero(), thr = Vec3<S>::Zero();
  Vec3<S> delta_hat_v = Vec3<S>::Zero(), delta_inj = Vec3<S>::Zero(), v_hat = Vec3<S>::Zero();
  Vec3<S> k_beta_q = Vec3<S>::Zero(), s_q = Vec3<S>::Zero();
  Vec4<S> q_err = Vec4<S>(S(1), S(0), S(0), S(0));
  Vec3<S> delta_hat_w = Vec3<S>::Zero(), tau = Vec3<S>::Zero();
  Vec3<S> p_C = Vec3<S>::Zero(), dv_c = Vec3<S>::Zero(), dw_c = Vec3<S>::Zero();
  Mat3<S> R_d = Mat3<S>::Identity();
};

template <typename S, int N = kNumRotors>
class FlightController {
 public:
  using Params = FlightParams<S, N>;
  static constexpr int kRotors = N;

  FlightController() = default;
  explicit FlightController(const FlightParams<S, N>& p) { configure(p); }

  /// False for invalid parameters, including a rotor layout without independent roll, pitch,
  /// yaw and thrust (mixer.hpp; layoutOk() tells that case apart).
  bool configure(const FlightParams<S, N>& p) {
    p_ = p;
    px4::MixerScales<S, N> sc;
    layout_ok_ = px4::multirotorScales<S, N>(p.rotor_pos, p.rotor_spin, sc);
    mixer_ = px4::MultirotorMixer<S, N>(layout_ok_ ? sc : px4::MixerScales<S, N>{});
    ok_ = p.valid() && layout_ok_;
    if (ok_) {
      I_inv_ = p.inertia.inverse();
      eso_p_.configure(p.L1, p.L2, p.eso_p);
      eso_w_.configure(p.L_w, p.eso_w, p.delta_w_max);
      pre_p_.configure(p.preset_p);
      pre_q_.configure(p.preset_q);
      inj_.configure(p.injection);
    }
    is_reset_ = false;
    flags_ = kFlightNotReset;
    out_ = FlightOutput<S, N>{};
    return ok_;
  }
  bool paramsOk() const { return ok_; }
  bool layoutOk() const { return layout_ok_; }
  const FlightParams<S, N>& params() const { return p_; }

  /// Start: observers and presets reset, one position and one attitude cycle at dt = 0.01 s / 0.004 s.
  bool reset(const FlightState<S>& x, const FlightSetpoint<S>& sp) {
    if (!ok_ || !finite(x, sp)) { flags_ = kFlightNotReset | kFlightInvalidInput; return false; }
    eso_p_.reset();
    eso_w_.reset();
    pre_p_.reset();
    pre_q_.reset();
    inj_.reset();
    diag_ = FlightDiagnostics<S>{};
    t_since_pos_ = S(0);
    thr_z_last_ = std::numeric_limits<S>::quiet_NaN();  // the first cycle is not slewed
    is_reset_ = true;
    std::uint32_t flags = 0;
    const Mat3<S> R = rotationFromQuat(x.q_WB);
    positionCycle(x, sp, R, S(0.01), flags);
    attitudeCycle(x, sp, R, S(0.004), flags);
    last_valid_ = x;
    p_last_cycle_ = x.p_W;
    omega_last_update_ = x.omega_B;
    dt_pos_last_ = S(0.01);
    position_resume_ = rate_resume_ = false;
    flags_ = flags;
    return true;
  }

  const FlightOutput<S, N>& update(const FlightState<S>& x_in, const FlightSetpoint<S>& sp, S dt,
                                bool position_tick, const FlightHealth<S>& health = {}) {
    std::uint32_t flags = 0;
    const bool pos_stale = !health.position_valid || !(health.position_age >= S(0)) ||
                           !(health.position_age <= p_.max_position_age);
    const bool imu_bad = !health.imu_valid;
    FlightState<S> x = x_in;
    if (pos_stale) { x.p_W = last_valid_.p_W; x.v_W = last_valid_.v_W; }
    if (imu_bad) { x.q_WB = last_valid_.q_WB; x.omega_B = last_valid_.omega_B; }
    if (!ok_ || !is_reset_) flags |= kFlightNotReset;
    if (!finite(x, sp) || !(dt > S(0)) || !std::isfinite(dt)) flags |= kFlightInvalidInput;
    if (flags) { flags_ = flags; return out_; }
    if (pos_stale) flags |= kFlightPositionStale;
    t_since_pos_ += dt;
    if (imu_bad) {
      // Hold everything; the position ESO's input integral no longer matches what flew: re-base both.
      flags |= kFlightImuInvalid;
      position_resume_ = rate_resume_ = true;
      flags_ = flags;
      return out_;
    }
    if (!pos_stale) {
      last_valid_.p_W = x.p_W;
      last_valid_.v_W = x.v_W;
    }
    last_valid_.q_WB = x.q_WB;
    last_valid_.omega_B = x.omega_B;
    const Mat3<S> R = rotationFromQuat(x.q_WB);
    if (pos_stale) {
      position_resume_ = true;
    } else if (position_tick) {
      S dt_pos = t_since_pos_;
      if (position_resume_) {
        eso_p_.shift(Vec3<S>(x.p_W - p_last_cycle_));
        dt_pos = dt_pos_last_;
        position_resume_ = false;
      }
      positionCycle(x, sp, R, dt_pos, flags);
      dt_pos_last_ = std::clamp(dt_pos, S(0.002), S(0.04));
      p_last_cycle_ = x.p_W;
      t_since_pos_ = S(0);
    }
    if (rate_resume_) {
      eso_w_.shift(Vec3<S>(x.omega_B - omega_last_update_));
      rate_resume_ = false;
    }
    attitudeCycle(x, sp, R, dt, flags);
    omega_last_update_ = x.omega_B;
    flags_ = flags;
    return out_;
  }

  std::uint32_t flags() const { return flags_; }
  const FlightDiagnostics<S>& diagnostics() const { return diag_; }
  const FlightOutput<S, N>& lastOutput() const { return out_; }
  const CascadeEso<S>& positionEso() const { return eso_p_; }
  const RateEso<S>& rateEso() const { return eso_w_; }
  const WeightedPreset<S>& positionPreset() const { return pre_p_; }
  const WeightedPreset<S>& attitudePreset() const { return pre_q_; }

 private:
  static bool finite(const FlightState<S>& x, const FlightSetpoint<S>& sp) {
    return x.p_W.allFinite() && x.v_W.allFinite() && x.q_WB.allFinite() && x.q_WB.norm() > S(1e-6) &&
           x.omega_B.allFinite() && x.joint_pos.allFinite() && sp.p_W.allFinite() &&
           sp.v_W.allFinite() && sp.a_W.allFinite() && std::isfinite(sp.yaw) && std::isfinite(sp.yaw_rate);
  }

  bool gated(const FlightState<S>& x) const { return p_.eso_height_gate && !(x.p_W(2) < p_.eso_gate_z); }

  void comTerms(const FlightState<S>& x, const Mat3<S>& R) {
    if (!p_.com_feedforward) {
      diag_.p_C.setZero(); diag_.dv_c.setZero(); diag_.dw_c.setZero();
      return;
    }
    diag_.p_C = p_.arm.comOffset(x.joint_pos);
    diag_.dv_c = comVelocityFeedforward(diag_.p_C, p_.arm.total_mass, x.omega_B, R);
    diag_.dw_c = comRateFeedforward(diag_.p_C, p_.arm.total_mass, R, I_inv_);
  }

  void positionCycle(const FlightState<S>& x, const FlightSetpoint<S>& sp, const Mat3<S>& R, S dt,
                     std::uint32_t& flags) {
    dt = std::clamp(dt, S(0.002), S(0.04));
    comTerms(x, R);
    const Vec3<S> e = x.p_W - sp.p_W, e_dot = x.v_W - sp.v_W;
    const WeightedPresetSample<S> b = pre_p_.step(e, e_dot, sp.p_W, dt);
    const Vec3<S> z = e - b.k_beta, z_dot = e_dot - b.k_beta_dot;
    const Vec3<S> s = z_dot + p_.Lambda_p.cwiseProduct(z);
    // One-step delay: Δ̂ is the one the observer produced in the previous cycle.
    const Vec3<S> raw = (p_.eso_compensation ? eso_p_.estimate() : Vec3<S>(Vec3<S>::Zero())) + diag_.dv_c;
    Vec3<S> inj = raw;
    if (p_.injection_protection) {
      const bool controlled[3] = {true, true, true};
      inj = inj_.step(raw, controlled, dt);
    }
    Vec3<S> a_cmd = -(p_.K_p.cwiseProduct(s) + p_.Lambda_p.cwiseProduct(z_dot) - b.k_beta_ddot + inj);
    if (p_.accel_feedforward) a_cmd += sp.a_W;
    if (gated(x)) {
      eso_p_.reset();
      flags |= kFlightEsoGated;
    } else {
      eso_p_.update(x.p_W, a_cmd + diag_.dv_c, dt);
    }
    Vec3<S> thr = hoverThrustMapping(a_cmd, p_.thrust);
    if (p_.thrust_z_slew > S(0) && std::isfinite(thr_z_last_)) {
      const S step = p_.thrust_z_slew * dt;
      thr(2) = std::clamp(thr(2), thr_z_last_ - step, thr_z_last_ + step);
      limitHorizontalThrust(thr, p_.thrust.thr_max);
    }
    thr_z_last_ = thr(2);
    diag_.R_d = px4::bodyzToAttitude<S>(Vec3<S>(-thr), sp.yaw);
    thrust_norm_ = std::clamp(thr.norm(), S(0), S(1));
    diag_.e_p = e;
    diag_.k_beta_p = b.k_beta;
    diag_.s_p = s;
    diag_.a_cmd = a_cmd;
    diag_.thr = thr;
    diag_.delta_hat_v = eso_p_.estimate();
    diag_.delta_inj = inj;
    diag_.v_hat = eso_p_.velocityEstimate();
  }

  void attitudeCycle(const FlightState<S>& x, const FlightSetpoint<S>& sp, const Mat3<S>& R, S dt,
                     std::uint32_t& flags) {
    dt = std::clamp(dt, S(0.0002), S(0.02));
    const Vec3<S> w = x.omega_B;
    Vec3<S> omega_r = R.transpose().col(2) * sp.yaw_rate;  // (Rᵀe3)·ψ̇_d
    omega_r = omega_r.cwiseMax(-p_.rate_max).cwiseMin(p_.rate_max);
    // ω_e = ω − ω_r through the core's error (ω_err = ω − R̃ᵀω_d with ω_d = R̃ ω_r).
    const Mat3<S> R_err = diag_.R_d.transpose() * R;
    AttitudeError<S> a = attitudeError(R, diag_.R_d, w, Vec3<S>(R_err * omega_r));
    if (!p_.flip_quaternion) {
      // q̃ = q_d⁻¹ ⊗ q with the signs as measured (q_d from R_d with w >= 0).
      Vec4<S> qd = quatFromRotation(diag_.R_d);
      Vec4<S> qd_inv(qd(0), -qd(1), -qd(2), -qd(3));
      Vec4<S> qe = quatMultiply(qd_inv, Vec4<S>(x.q_WB / x.q_WB.norm()));
      a.q_err = qe / qe.norm();
      a.Q = quatKinematicsMatrix(a.q_err);
      const Vec3<S> qv = a.q_err.template tail<3>();
      a.qv_dot = S(0.5) * a.Q * a.omega_err;
      a.q0_dot = S(-0.5) * qv.dot(a.omega_err);
    }
    const S q0 = a.q_err(0);
    const Vec3<S> qv = a.q_err.template tail<3>();
    const Vec4<S> qd_now = quatFromRotation(diag_.R_d);
    if (std::fabs(q0) < S(1e-3)) {
      eso_w_.reset();
      pre_q_.reset();
      flags |= kFlightSmallQ0;
      diag_.tau.setZero();
      output(Vec3<S>::Zero(), flags);
      return;
    }
    const WeightedPresetSample<S> b = pre_q_.step(qv, a.qv_dot, Vec3<S>(qd_now.template tail<3>()), dt);
    const Vec3<S> z = qv - b.k_beta, z_dot = a.qv_dot - b.k_beta_dot;
    const Vec3<S> s = z_dot + p_.Lambda_q.cwiseProduct(z);
    const Vec3<S> f = attitudeDrift(a, w, Vec3<S>(Vec3<S>::Zero()), Vec3<S>(Vec3<S>::Zero()),
                                    p_.inertia, I_inv_);
    const Vec3<S> dh = (p_.eso_compensation ? eso_w_.estimate() : Vec3<S>(Vec3<S>::Zero())) + diag_.dw_c;
    // Q⁻¹ = (q0² I + v vᵀ − q0 [v]x) / (q0 (q0² + |v|²)).
    const Mat3<S> Q_inv = (q0 * q0 * Mat3<S>::Identity() + qv * qv.transpose() - q0 * skew(qv)) /
                          (q0 * (q0 * q0 + qv.squaredNorm()));
    const Vec3<S> rhs = -f - S(0.5) * a.Q * dh + b.k_beta_ddot - p_.Lambda_q.cwiseProduct(z_dot) -
                        p_.K_q.cwiseProduct(s);
    const Vec3<S> tau = S(2) * p_.inertia * (Q_inv * rhs);
    if (!tau.allFinite()) { flags |= kFlightInvalidInput; return; }
    if (gated(x)) {
      eso_w_.reset();
      flags |= kFlightEsoGated;
    } else {
      const Vec3<S> u = I_inv_ * (tau - w.cross(p_.inertia * w)) + diag_.dw_c;
      eso_w_.update(w, u, dt);
    }
    diag_.k_beta_q = b.k_beta;
    diag_.s_q = s;
    diag_.q_err = a.q_err;
    diag_.delta_hat_w = eso_w_.estimate();
    diag_.tau = tau;
    output(tau, flags);
  }

  void output(const Vec3<S>& tau, std::uint32_t& flags) {
    Vec3<S> tn = tau / p_.tau_coe;
    if ((tn.cwiseAbs().array() > S(1)).any()) flags |= kFlightTorqueClipped;
    tn = tn.cwiseMax(S(-1)).cwiseMin(S(1));
    out_.torque_norm = tn;
    out_.thrust_norm = thrust_norm_;
    out_.motor = mixer_.mix(tn(0), tn(1), tn(2), thrust_norm_);
    const px4::MixerSaturation& st = mixer_.saturation();
    if (st.roll_pos || st.roll_neg || st.pitch_pos || st.pitch_neg || st.yaw_pos || st.yaw_neg ||
        st.thrust_pos || st.thrust_neg)
      flags |= kFlightMixerSaturated;
    out_.rotor_thrust = p_.thrust_max_N * out_.motor;
  }

  FlightParams<S, N> p_{};
  bool ok_ = false, is_reset_ = false, layout_ok_ = false;
  std::uint32_t flags_ = kFlightNotReset;
  Mat3<S> I_inv_ = Mat3<S>::Identity();
  CascadeEso<S> eso_p_{};
  RateEso<S> eso_w_{};
  WeightedPreset<S> pre_p_{}, pre_q_{};
  ProtectedInjection<S> inj_{};
  px4::MultirotorMixer<S, N> mixer_{};
  S thrust_norm_ = S(0);
  S thr_z_last_ = std::numeric_limits<S>::quiet_NaN();  // thr_z of the previous position cycle
  S t_since_pos_ = S(0);
  FlightState<S> last_valid_{};            // newest usable measurements
  Vec3<S> p_last_cycle_ = Vec3<S>::Zero();  // position of the last position cycle
  Vec3<S> omega_last_update_ = Vec3<S>::Zero();  // rate of the last attitude cycle
  S dt_pos_last_ = S(0.01);                // step of the last normal position cycle, s
  bool position_resume_ = false, rate_resume_ = false;  // re-base the observers at the next cycle
  FlightDiagnostics<S> diag_{};
  FlightOutput<S, N> out_{};
};

}  // namespace pregme::flight
