// pregme/controller.hpp — the PreGME controller: two variable-gain ESOs, envelopes and preset
// error trajectories, the sliding-mode position law, desired attitude, the quaternion attitude
// law and the quad-X allocation, in one allocation-free object.
//
// Conventions: types.hpp (NED/FRD, n = e3, Hamilton scalar-first q_WB). SI units.
//
// One call per attitude tick:  update(state, setpoint, dt, position_tick).
//  1. The input applied since the previous tick is reconstructed: the rotor thrusts allocated at
//     the previous tick, passed through the first-order motor model (time constant
//     motor_time_constant, 0: none; exact mean over the interval; eso_motor_model = false: the
//     allocated thrusts without lag, the paper's literal reading), give (T, τ); with the R and ω
//     measured at the previous tick they give u_v = g n − T R n/m and u_ω = I⁻¹(τ − ω×Iω). The
//     attitude ESO uses u_ω of the last interval, the position ESO the mean of u_v over its interval.
//  2. If position_tick (a new motion-capture sample, 100 Hz): position ESO (x = v), β_p, the law
//       T_vec = m(g n + Δ̂_v − p_d'' − β_p'' + Λ_p z_p' + K_p s_p),  z_p = p̃ − β_p,  s_p = z_p' + Λ_p z_p,
//     T_vec through the thrust-vector limit (saturation_limits: tilt <= tilt_max, collective in
//     [thrust_min_share, thrust_max_share]·Σ f_max, altitude never traded; limits.hpp; flags
//     kTiltLimited / kThrustLimited, the demand before the cut in Diagnostics::T_vec_demand),
//     R_d from T_vec and ψ_d; ω_d, ω_d' by filtered numerical differentiation of the R_d history:
//       ω_raw = log(R_d,prevᵀ R_d)/Δt, first-order low-pass (time constant omega_d_filter_s),
//       ω_d' = low-passed difference of the filtered ω_d; both clamped to omega_d_max / omega_d_dot_max.
//     Between position ticks R_d, T, ω_d and ω_d' are held.
//  3. Attitude ESO (x = ω), β_q, attitude error, f, and the law
//       τ = 2 I Q_g⁻¹(−f − ½QΔ̂_ω + β_q'' − Λ_q z_q' − K_q s_q),  z_q = q̃_v − β_q,  s_q = z_q' + Λ_q z_q,
//     with Q_g = Q evaluated at max(q̃0, q0_min) (flag kQ0Guard when it bites).
//  4. Allocation of (T, τ); the achieved pair is the ESOs' next input.
// Ablations: eso_compensation = false uses Δ̂ ≡ 0 in both laws (the ESOs still run, for logging;
// the paper's Baseline II); preset_trajectory = false uses β ≡ 0 (Baseline III).
// envelope_shaping = false: the envelope ρ(t) no longer shapes the control. The laws never read ρ
// (they act on z = ξ̃ − β, not on a ρ-normalised error: PreGME has no barrier or error
// transformation); ρ enters only through the preset rate c of feasible_preset, as the Lemma's lower
// bound (6) and the attitude-step bound (4) of limits.hpp. Off, c comes from the actuator bounds
// alone; β, the gains and the laws are the same. With feasible_preset = false (fixed c) or
// preset_trajectory = false it changes nothing.
// Manoeuvre time starts at reset() and restarts at restartManoeuvre(); each update() then advances
// it by its dt (the position clock by the position interval), so the update right after a restart
// sees t = dt (attitude) or the time since the last position tick: β is then up to one period
// ahead of the restart instant (for a 0.8 m step, |Δβ| ≈ ½|β''(0)| (10 ms)² = 2.4e-4 m). The attitude envelope and
// preset trajectory restart there only if restart_attitude_on_manoeuvre (default false: β_q then
// starts once, at reset, and a position step does not deliberately slow the attitude loop to 1/l_q).
// With restart_attitude_envelope (default true) the attitude ENVELOPE restarts at each manoeuvre
// (ρ_q back to ρ0_q) while β_q continues smoothly (re-started from its own value and rate), so the
// attitude error that a position step causes is judged against ρ0_q, not the decayed ρ_q.
//
// Saturation (what keeps the promise at the actuator limits):
//  * feasible_preset (default true): at each (re)start of β_p its rate c is chosen per manoeuvre
//    by the rule in limits.hpp (feasiblePresetRate): the preset's peak acceleration fits the tilt
//    and thrust limits and the motor lag, the attitude step it causes fits the restarted ρ_q, and
//    the Lemma's lower bound on c holds; the configured c is the upper bound. kPresetInfeasible when
//    no c meets both ends (c then takes the Lemma's bound). false: the paper's fixed c. It also
//    keeps the restart's step in R_d out of ω_d: the first position tick after a restart records
//    R_d without differentiating it (a step is not a rate to feed forward).
//  * Nothing else integrates while saturated: the ESOs take the achieved, lagged thrust as input
//    (above), the position law has no integrator, ω_d's filter is clamped after each step, and the
//    thrust-vector limit is continuous, so the R_d it gives has no steps to differentiate.
//
// Invalid input (NaN/inf in the state or setpoint, dt <= 0, update before reset, invalid
// parameters): nothing is updated, the previous command is returned (hover thrust before the
// first valid update), and kInvalidInput / kInvalidParams / kNotReset is set. The command is never NaN.
//
// Stale or invalid measurements (MeasurementHealth, the optional last argument of update()):
//  * position stale: !position_valid, or position_age (time since the motion-capture sample was
//    taken) above max_position_age or not finite. The position loop does not run: the position ESO
//    is frozen (its Δ̂_v held), R_d and T from the last valid position tick are held, and
//    kPositionStale is set on every such tick (a negative age counts as stale too). The manoeuvre clock keeps running. At the first
//    valid position tick afterwards the ESO is re-based on the new measurement with Δ̂_v kept
//    (h = x − e, so no estimate jump from the motion during the outage), and the input integral
//    restarts there.
//  * attitude invalid: !attitude_valid. The attitude ESO is frozen, the previous command is held
//    (as for invalid input), the motor model still advances, and kAttitudeStale is set.
// Non-finite numbers in a measurement the health says is stale are ignored (no kInvalidInput):
// a dropped sensor may well deliver NaN.
#pragma once

#include <cmath>
#include <cstdint>

#include "pregme/allocation.hpp"
#include "pregme/attitude.hpp"
#include "pregme/envelope.hpp"
#include "pregme/eso.hpp"
#include "pregme/limits.hpp"
#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme {

/// Bits of Status::flags. They describe the last update() (position bits: the last position tick).
enum StatusFlag : std::uint32_t {
  kStatusOk = 0,
  kInvalidInput = 1u << 0,       ///< NaN/inf in state or setpoint, or dt <= 0: update skipped
  kInvalidParams = 1u << 1,      ///< configure() rejected the parameters
  kNotReset = 1u << 2,           ///< update() before reset()
  kThrustSaturated = 1u << 3,    ///< allocation changed T
  kTorqueSaturated = 1u << 4,    ///< allocation changed τ (yaw first)
  kQ0Guard = 1u << 5,            ///< q̃0 < q0_min: Q evaluated at q0_min
  kZeroThrustVector = 1u << 6,   ///< ‖T_vec‖ below min_thrust: previous thrust axis kept
  kHeadingSingular = 1u << 7,    ///< thrust axis along the heading vector: fallback heading
  kEnvelopeTooSmall = 1u << 8,   ///< at (re)start some |ξ̃_i(0)| >= ρ0_i: the envelope cannot hold
  kOmegaDClamped = 1u << 9,      ///< ω_d or ω_d' hit its clamp
  kPositionStale = 1u << 10,     ///< position measurement stale/invalid: position loop frozen and held
  kAttitudeStale = 1u << 11,     ///< attitude/rate measurement invalid: ESO frozen, command held
  kTiltLimited = 1u << 12,       ///< the position law's thrust vector was cut by the tilt limit
  kThrustLimited = 1u << 13,     ///< the position law's collective thrust was cut to its limits
  kPresetInfeasible = 1u << 14,  ///< at the last (re)start no c met both the actuators and the Lemma
};

/// Health of the measurements passed to one update() (the default: everything fresh).
template <typename S>
struct MeasurementHealth {
  bool position_valid = true;  ///< motion-capture position (and the velocity from it) usable
  S position_age = S(0);       ///< s since the position sample was taken, >= 0
  bool attitude_valid = true;  ///< attitude and gyro rate usable
};

/// Gains and shapes of one loop (position or attitude).
template <typename S>
struct LoopParams {
  EnvelopeParams<S> envelope{};              ///< ρ0, ρ∞, l, c (units of the error: m or 1)
  Vec3<S> alpha = Vec3<S>::Constant(S(1));   ///< ESO α > 0, 1/s
  Vec3<S> eps = Vec3<S>::Constant(S(0.5));   ///< ESO ε ∈ (0, 1)
  Vec3<S> K = Vec3<S>::Constant(S(3));       ///< diag(K) > 0, 1/s
  Vec3<S> Lambda = Vec3<S>::Constant(S(3));  ///< diag(Λ) > 0, 1/s
};

/// Everything the controller needs but the rotors. valid() checks every range stated here.
template <typename S>
struct ControllerParamsBase {
  S mass = S(7.926);                          ///< m_B + m_R > 0, kg
  Mat3<S> inertia = Mat3<S>::Identity();      ///< I, base inertia, FRD, kg·m², symmetric positive definite
  S gravity = S(9.81);                        ///< g > 0, m/s²
  LoopParams<S> position{};
  LoopParams<S> attitude{};
  S w = S(0.5);                               ///< gain-function shape w > 0
  S d = S(5);                                 ///< gain-function shape d >= 0
  ObserverGain gain = ObserverGain::kVariable;
  bool eso_compensation = true;               ///< false: Baseline II (Δ̂ ≡ 0 in the laws)
  bool preset_trajectory = true;              ///< false: Baseline III (β ≡ 0)
  bool envelope_shaping = true;               ///< false: ρ does not bound the feasible c (header)
  bool restart_attitude_on_manoeuvre = false;
  S q0_min = S(0.1);                          ///< q̃0 guard, (0, 1)
  S min_thrust = S(1e-3);                     ///< ‖T_vec‖ below this is "zero", N, > 0
  S omega_d_filter_s = S(0.02);               ///< ω_d low-pass time constant, s, >= 0 (0: raw)
  S omega_d_max = S(10);                      ///< |ω_d| clamp per axis, rad/s, > 0
  S omega_d_dot_max = S(100);                 ///< |ω_d'| clamp per axis, rad/s², > 0
  bool omega_d_feedforward = true;            ///< false: ω_d = ω_d' = 0
  S motor_time_constant = S(0);               ///< the vehicle's rotor thrust lag behind its command, s, >= 0 (0: none)
  bool eso_motor_model = true;                ///< ESO input through the motor lag (false: commanded, no lag)
  S max_position_age = S(0.1);                ///< older position samples are stale, s, > 0
  bool saturation_limits = true;              ///< false: no tilt/thrust limit in the position law
  S tilt_max = S(0.78539816339744831);        ///< tilt limit of the thrust vector, rad, (0, π/2]
  S thrust_max_share = S(0.9);                ///< position law's collective thrust <= this · Σ f_max, (0, 1]
  S thrust_min_share = S(0.05);               ///< ... >= this · Σ f_max, [0, thrust_max_share)
  bool feasible_preset = true;                ///< choose c per manoeuvre (limits.hpp); false: fixed c
  S preset_accel_share = S(0.5);              ///< κ: headroom share of the preset, (0, 1]
  S preset_attitude_share = S(0.5);           ///< κ_q: attitude step at a restart <= κ_q ρ0_q, (0, 1)
  S preset_lag_rate = S(0.25);                ///< max c·τ_m, > 0
  S preset_envelope_margin = S(0.5);          ///< μ: the Lemma's ε = μ ρ∞_p, (0, 1)
  bool restart_attitude_envelope = true;      ///< restart ρ_q (β_q continues) at each manoeuvre

  bool valid() const {
    auto pos3 = [](const Vec3<S>& v) { return v.allFinite() && (v.array() > S(0)).all(); };
    auto loop_ok = [&](const LoopParams<S>& l) {
      return l.envelope.valid() && pos3(l.alpha) && l.eps.allFinite() &&
             (l.eps.array() > S(0)).all() && (l.eps.array() < S(1)).all() && pos3(l.K) &&
             pos3(l.Lambda);
    };
    const bool inertia_ok = inertia.allFinite() &&
                            (inertia - inertia.transpose()).cwiseAbs().maxCoeff() <=
                                S(1e-6) * inertia.cwiseAbs().maxCoeff() &&
                            inertia(0, 0) > S(0) && inertia.determinant() > S(0) &&
                            inertia.template topLeftCorner<2, 2>().determinant() > S(0);
    return std::isfinite(mass) && mass > S(0) && inertia_ok && std::isfinite(gravity) &&
           gravity > S(0) && loop_ok(position) && loop_ok(attitude) && std::isfinite(w) &&
           w > S(0) && std::isfinite(d) && d >= S(0) && q0_min > S(0) && q0_min < S(1) &&
           min_thrust > S(0) && omega_d_filter_s >= S(0) && omega_d_max > S(0) &&
           omega_d_dot_max > S(0) && std::isfinite(min_thrust) && std::isfinite(omega_d_filter_s) &&
           std::isfinite(motor_time_constant) && motor_time_constant >= S(0) &&
           std::isfinite(max_position_age) && max_position_age > S(0) &&
           tilt_max > S(0) && tilt_max <= S(1.5707963267948966) && thrust_max_share > S(0) &&
           thrust_max_share <= S(1) && thrust_min_share >= S(0) &&
           thrust_min_share < thrust_max_share && preset_accel_share > S(0) &&
           preset_accel_share <= S(1) && preset_attitude_share > S(0) &&
           preset_attitude_share < S(1) && std::isfinite(preset_lag_rate) &&
           preset_lag_rate > S(0) && preset_envelope_margin > S(0) && preset_envelope_margin < S(1);
  }
};

/// Everything the controller needs, for N rotors (the allocation checks the rotors).
template <typename S, int N = kNumRotors>
struct ControllerParams : ControllerParamsBase<S> {
  RotorGeometry<S, N> rotors{};
};

/// Measured (estimated) vehicle state.
template <typename S>
struct VehicleState {
  Vec3<S> p_W = Vec3<S>::Zero();                     ///< position, NED, m
  Vec3<S> v_W = Vec3<S>::Zero();                     ///< velocity, NED, m/s
  Vec4<S> q_WB = Vec4<S>(S(1), S(0), S(0), S(0));    ///< attitude, scalar-first (normalised here)
  Vec3<S> omega_B = Vec3<S>::Zero();                 ///< body rate, FRD, rad/s
};

/// Position setpoint.
template <typename S>
struct Setpoint {
  Vec3<S> p_W = Vec3<S>::Zero();  ///< p_d, m
  Vec3<S> v_W = Vec3<S>::Zero();  ///< p_d', m/s
  Vec3<S> a_W = Vec3<S>::Zero();  ///< p_d'', m/s²
  S yaw = S(0);                   ///< ψ_d, rad
};

/// Status of the last update.
struct Status {
  std::uint32_t flags = kNotReset;
  std::uint32_t q0_guard_count = 0;   ///< attitude ticks with the q̃0 guard active since reset
  std::uint32_t invalid_count = 0;    ///< skipped updates since reset
  std::uint32_t position_stale_count = 0;  ///< attitude ticks with a stale position since reset
  std::uint32_t attitude_stale_count = 0;  ///< attitude ticks with an invalid attitude since reset
};

/// Internals for logging and tests (all from the last update).
template <typename S>
struct Diagnostics {
  S t_manoeuvre_p = S(0), t_manoeuvre_q = S(0);  ///< s since the (re)start of each envelope
  Vec3<S> rho_p = Vec3<S>::Zero(), beta_p = Vec3<S>::Zero();
  Vec3<S> z_p = Vec3<S>::Zero(), s_p = Vec3<S>::Zero();
  Vec3<S> rho_q = Vec3<S>::Zero(), beta_q = Vec3<S>::Zero();
  Vec3<S> z_q = Vec3<S>::Zero(), s_q = Vec3<S>::Zero();
  Vec3<S> delta_hat_v = Vec3<S>::Zero(), delta_hat_w = Vec3<S>::Zero();
  Vec3<S> T_vec = Vec3<S>::Zero();         ///< force vector after the thrust-vector limit, N
  Vec3<S> T_vec_demand = Vec3<S>::Zero();  ///< the law's force vector before the limit, N
  Vec3<S> c_p = Vec3<S>::Zero();           ///< c of the current position manoeuvre, 1/s
  Vec3<S> peak_accel_p = Vec3<S>::Zero();  ///< its preset's peak |β_p''| per axis, m/s²
  Mat3<S> R_d = Mat3<S>::Identity();
  Vec4<S> q_err = Vec4<S>(S(1), S(0), S(0), S(0));
  Vec3<S> omega_d = Vec3<S>::Zero(), omega_d_dot = Vec3<S>::Zero();
  S thrust_cmd = S(0);            ///< T = ‖T_vec‖ requested, N
  Vec3<S> torque_cmd = Vec3<S>::Zero();  ///< τ requested, N·m
};

template <typename S, int N = kNumRotors>
class PreGMEController {
 public:
  using Params = ControllerParams<S, N>;
  using Command = AllocationResult<S, N>;
  static constexpr int kRotors = N;

  PreGMEController() = default;
  explicit PreGMEController(const ControllerParams<S, N>& p) { configure(p); }

  /// Set the parameters. Returns false (and flags kInvalidParams) if they are invalid; the
  /// controller then only ever returns the hover command.
  bool configure(const ControllerParams<S, N>& p) {
    p_ = p;
    params_ok_ = p.valid() && alloc_.configure(p.rotors);
    if (params_ok_) {
      inertia_inv_ = p.inertia.inverse();
      inertia_diagonal_ = isDiagonal(p.inertia) && isDiagonal(inertia_inv_);
      EsoParams<S> ev{p.position.alpha, p.position.eps, p.w, p.d, p.gain};
      EsoParams<S> ew{p.attitude.alpha, p.attitude.eps, p.w, p.d, p.gain};
      eso_v_.setParams(ev);
      eso_w_.setParams(ew);
      env_p_.setParams(p.position.envelope);
      env_q_.setParams(p.attitude.envelope);
      pre_p_.setParams(p.position.envelope);
      pre_q_.setParams(p.attitude.envelope);
      const S f_sum = S(N) * p.rotors.thrust_max;
      T_lim_min_ = p.thrust_min_share * f_sum;
      T_lim_max_ = p.thrust_max_share * f_sum;
      tau_eso_ = p.eso_motor_model ? p.motor_time_constant : S(0);
      motor_dt_ = S(-1);
      tan_tilt_ = std::tan(p.tilt_max);
      cos_tilt_ = std::cos(p.tilt_max);
    }
    is_reset_ = false;
    status_ = Status{};
    status_.flags = params_ok_ ? kNotReset : (kNotReset | kInvalidParams);
    last_ = hoverCommand();
    return params_ok_;
  }

  const ControllerParams<S, N>& params() const { return p_; }
  bool paramsOk() const { return params_ok_; }

  /// Start from the first measurement: ESOs at h = x, envelopes and preset trajectories
  /// restarted, R_d and the command computed at zero manoeuvre time. Returns false on invalid input.
  bool reset(const VehicleState<S>& x, const Setpoint<S>& sp) {
    status_ = Status{};
    is_reset_ = false;  // a rejected reset leaves the controller un-reset, not in its old state
    if (!params_ok_) {
      status_.flags = kInvalidParams | kNotReset;
      return false;
    }
    if (!inputFinite(x, sp)) {
      status_.flags = kInvalidInput | kNotReset;
      return false;
    }
    q_unit_ = x.q_WB / x.q_WB.norm();  // > 1e-6 (inputFinite)
    const Mat3<S> R = rotationFromUnitQuat(q_unit_);
    eso_v_.reset(x.v_W);
    eso_w_.reset(x.omega_B);
    last_valid_ = x;
    position_was_stale_ = false;
    u_v_int_.setZero();
    t_int_ = S(0);
    diag_ = Diagnostics<S>{};
    have_R_d_prev_ = false;  // ω_d starts at 0; the first position tick only records R_d
    omega_d_f_.setZero();
    omega_d_dot_f_.setZero();
    last_ = hoverCommand();
    rotor_applied_ = last_.rotor_thrust;  // "has been hovering": the motors are at hover thrust
    is_reset_ = true;
    std::uint32_t flags = 0;
    restartPosition(x, sp, R, true, flags);
    positionLaw(x, sp, R, flags);
    restartAttitude(x, R, flags);
    attitudeLawAndAllocate(x, R, flags);
    status_.flags = flags;
    return true;
  }

  /// A new manoeuvre starts now (e.g. a setpoint step): restart the position envelope and
  /// preset trajectory from the current error (and the attitude ones if configured so).
  void restartManoeuvre(const VehicleState<S>& x, const Setpoint<S>& sp) {
    if (!is_reset_ || !params_ok_ || !inputFinite(x, sp)) return;
    std::uint32_t flags = 0;
    const Mat3<S> R = rotationFromQuat(x.q_WB);
    restartPosition(x, sp, R, p_.restart_attitude_on_manoeuvre || p_.restart_attitude_envelope, flags);
    if (p_.restart_attitude_on_manoeuvre) {
      positionLaw(x, sp, R, flags);
      restartAttitude(x, R, flags);
    } else if (p_.restart_attitude_envelope) {
      // ρ_q restarts; β_q goes on from where it is (same value and rate, a fresh decay).
      const PresetSample<S> b = pre_q_.sampleFromDecays(clock_q_.E(), clock_q_.F());
      pre_q_.restart(b.beta, b.beta_dot);
      diag_.t_manoeuvre_q = S(0);
      clock_q_.restart(p_.attitude.envelope.l, pre_q_.c());
    }
    if (p_.feasible_preset) have_R_d_prev_ = false;  // the restart's step in R_d is no rate
    status_.flags |= flags;
  }

  /// One attitude tick, dt seconds after the previous one. position_tick: run the position
  /// loop too (a new motion-capture sample). Returns the allocated command.
  /// health: which measurements are usable (see the header comment); default all fresh.
  const AllocationResult<S, N>& update(const VehicleState<S>& x_in, const Setpoint<S>& sp, S dt,
                                    bool position_tick,
                                    const MeasurementHealth<S>& health = MeasurementHealth<S>{}) {
    std::uint32_t flags = 0;
    const bool pos_stale = !health.position_valid || !(health.position_age >= S(0)) ||
                           !(health.position_age <= p_.max_position_age);
    const bool att_stale = !health.attitude_valid;
    // Stale parts are replaced by the last valid ones before the finiteness check (a copy of the
    // input only then).
    VehicleState<S> x_held;
    if (pos_stale || att_stale) {
      x_held = x_in;
      if (pos_stale) {
        x_held.p_W = last_valid_.p_W;
        x_held.v_W = last_valid_.v_W;
      }
      if (att_stale) {
        x_held.q_WB = last_valid_.q_WB;
        x_held.omega_B = last_valid_.omega_B;
      }
    }
    const VehicleState<S>& x = (pos_stale || att_stale) ? x_held : x_in;
    if (!params_ok_) flags |= kInvalidParams;
    if (!is_reset_) flags |= kNotReset;
    if (!inputFinite(x, sp) || !(dt > S(0)) || !std::isfinite(dt)) flags |= kInvalidInput;
    if (flags != 0) {
      status_.flags = flags;
      ++status_.invalid_count;
      return last_;
    }
    if (pos_stale) {
      flags |= kPositionStale;
      ++status_.position_stale_count;
      position_was_stale_ = true;
    } else {
      last_valid_.p_W = x.p_W;
      last_valid_.v_W = x.v_W;
    }
    if (att_stale) {
      // Attitude unusable: nothing can be computed; hold the command, keep the clocks and the
      // motor model going, freeze both observers (the position one too: its input needs R).
      flags |= kAttitudeStale | (pos_stale ? kPositionStale : 0u);
      ++status_.attitude_stale_count;
      (void)appliedRotorThrust(dt);
      diag_.t_manoeuvre_q += dt;
      clock_q_.advance(dt);
      t_int_ += dt;
      position_was_stale_ = true;  // the position ESO's input integral is void: re-base it
      status_.flags = flags;
      return last_;
    }
    last_valid_.q_WB = x.q_WB;
    last_valid_.omega_B = x.omega_B;
    if (pos_stale) position_tick = false;
    q_unit_ = x.q_WB / x.q_WB.norm();  // > 1e-6 (inputFinite)
    const Mat3<S> R = rotationFromUnitQuat(q_unit_);
    // 1. The input applied over the last interval, then the attitude ESO.
    const VecN<S, N> f_mean = appliedRotorThrust(dt);
    const Vec4<S> wrench = alloc_.effectiveness() * f_mean;
    const Vec3<S> u_v = p_.gravity * e3() - (wrench(0) / p_.mass) * b3_prev_;
    const Vec3<S> u_w = inertiaInvTimes(Vec3<S>(Vec3<S>(wrench.template tail<3>()) - gyro_prev_));
    u_v_int_ += u_v * dt;
    t_int_ += dt;
    diag_.t_manoeuvre_q += dt;
    clock_q_.advance(dt);
    eso_w_.update(x.omega_B, u_w, dt);
    // 2. Position loop.
    if (position_tick && position_was_stale_) {
      // First valid sample after an outage: the ESO is re-based (Δ̂_v kept), the integral restarts.
      diag_.t_manoeuvre_p += t_int_;
      clock_p_.advance(t_int_);
      eso_v_.rebase(x.v_W);
      u_v_int_.setZero();
      t_int_ = S(0);
      position_was_stale_ = false;
      positionLaw(x, sp, R, flags);
      have_R_d_prev_ = false;  // no R_d derivative across the gap: ω_d restarts from the next tick
      differentiateRd(S(1), flags);
    } else if (position_tick) {
      diag_.t_manoeuvre_p += t_int_;
      clock_p_.advance(t_int_);
      eso_v_.update(x.v_W, u_v_int_ / t_int_, t_int_);
      const S dt_p = t_int_;
      u_v_int_.setZero();
      t_int_ = S(0);
      positionLaw(x, sp, R, flags);
      differentiateRd(dt_p, flags);
    }
    // 3-4. Attitude loop and allocation.
    attitudeLawAndAllocate(x, R, flags);
    status_.flags = flags;
    return last_;
  }

  const Status& status() const { return status_; }
  const Diagnostics<S>& diagnostics() const { return diag_; }
  const AllocationResult<S, N>& lastCommand() const { return last_; }
  const VariableGainEso<S>& positionEso() const { return eso_v_; }
  const VariableGainEso<S>& attitudeEso() const { return eso_w_; }
  const Allocator<S, N>& allocator() const { return alloc_; }

 private:
  static Vec3<S> e3() { return Vec3<S>(S(0), S(0), S(1)); }

  static bool inputFinite(const VehicleState<S>& x, const Setpoint<S>& sp) {
    // v − v is 0 for a finite v and NaN for ±inf or NaN, so the sum is 0 exactly when all are finite.
    const S z = (x.p_W - x.p_W).sum() + (x.v_W - x.v_W).sum() + (x.q_WB - x.q_WB).sum() +
                (x.omega_B - x.omega_B).sum() + (sp.p_W - sp.p_W).sum() + (sp.v_W - sp.v_W).sum() +
                (sp.a_W - sp.a_W).sum() + (sp.yaw - sp.yaw);
    return z == S(0) && x.q_WB.squaredNorm() > S(1e-12);
  }

  AllocationResult<S, N> hoverCommand() const {
    if (!params_ok_) {
      AllocationResult<S, N> h;
      h.rotor_thrust.setConstant(p_.mass * p_.gravity / S(N));
      h.thrust = p_.mass * p_.gravity;
      if (!std::isfinite(h.thrust)) { h.rotor_thrust.setZero(); h.thrust = S(0); }
      return h;
    }
    return alloc_.allocate(p_.mass * p_.gravity, Vec3<S>::Zero());
  }

  void restartPosition(const VehicleState<S>& x, const Setpoint<S>& sp, const Mat3<S>& R,
                       bool attitude_restarts, std::uint32_t& flags) {
    const Vec3<S> xi = x.p_W - sp.p_W, xi_dot = x.v_W - sp.v_W;
    if (p_.feasible_preset && p_.preset_trajectory) {
      PresetFeasibilityInput<S> in;
      in.xi0 = xi;
      in.xi0_dot = xi_dot;
      in.envelope = p_.position.envelope;
      const Vec3<S> dh = p_.eso_compensation ? eso_v_.estimate() : Vec3<S>(Vec3<S>::Zero());
      in.w0 = p_.gravity * e3() + dh - sp.a_W;
      in.mass = p_.mass;
      in.T_min = p_.saturation_limits ? T_lim_min_ : S(0);
      in.T_max = p_.saturation_limits ? T_lim_max_ : S(N) * p_.rotors.thrust_max;
      in.tilt_max = p_.saturation_limits ? p_.tilt_max : S(1.5707963267948966);
      in.motor_time_constant = p_.motor_time_constant;
      in.accel_share = p_.preset_accel_share;
      in.attitude_share = p_.preset_attitude_share;
      in.lag_rate = p_.preset_lag_rate;
      in.envelope_margin = p_.preset_envelope_margin;
      in.check_attitude = attitude_restarts && p_.envelope_shaping;
      in.envelope_bound = p_.envelope_shaping;
      in.attitude_rho0 = p_.attitude.envelope.rho0;
      in.R = R;
      in.R_fallback = have_R_d_prev_ ? diag_.R_d : R;
      in.yaw = sp.yaw;
      in.min_thrust = p_.min_thrust;
      const PresetRate<S> rate = feasiblePresetRate(in);
      pre_p_.restart(xi, xi_dot, rate.c);
      diag_.peak_accel_p = rate.peak_accel;
      if (!rate.feasible) flags |= kPresetInfeasible;
    } else {
      pre_p_.restart(xi, xi_dot);
      diag_.peak_accel_p.setZero();
    }
    diag_.c_p = pre_p_.c();
    diag_.t_manoeuvre_p = S(0);
    clock_p_.restart(p_.position.envelope.l, pre_p_.c());
    diag_.rho_p = env_p_.rho(S(0));  // the log shows the restarted envelope from this tick on
    diag_.beta_p = xi;
    if ((xi.cwiseAbs().array() >= p_.position.envelope.rho0.array()).any()) flags |= kEnvelopeTooSmall;
  }

  void restartAttitude(const VehicleState<S>& x, const Mat3<S>& R, std::uint32_t& flags) {
    const AttitudeError<S> a = attitudeError(R, diag_.R_d, x.omega_B, Vec3<S>(Vec3<S>::Zero()));
    const Vec3<S> qv = a.q_err.template tail<3>();
    pre_q_.restart(qv, a.qv_dot);
    diag_.t_manoeuvre_q = S(0);
    clock_q_.restart(p_.attitude.envelope.l, pre_q_.c());
    if ((qv.cwiseAbs().array() >= p_.attitude.envelope.rho0.array()).any()) flags |= kEnvelopeTooSmall;
  }

  void positionLaw(const VehicleState<S>& x, const Setpoint<S>& sp, const Mat3<S>& R,
                   std::uint32_t& flags) {
    const LoopParams<S>& lp = p_.position;
    const Vec3<S>& E = clock_p_.E();  // e^{−l t}, shared by ρ_p and β_p
    const PresetSample<S> b = p_.preset_trajectory ? pre_p_.sampleFromDecays(E, clock_p_.F()) : PresetSample<S>{};
    const Vec3<S> xi = x.p_W - sp.p_W, xi_dot = x.v_W - sp.v_W;
    const Vec3<S> z = xi - b.beta, z_dot = xi_dot - b.beta_dot;
    const Vec3<S> s = z_dot + lp.Lambda.cwiseProduct(z);
    const Vec3<S> dh = p_.eso_compensation ? eso_v_.estimate() : Vec3<S>(Vec3<S>::Zero());
    const Vec3<S> T_demand = p_.mass * (p_.gravity * e3() + dh - sp.a_W - b.beta_ddot +
                                        lp.Lambda.cwiseProduct(z_dot) + lp.K.cwiseProduct(s));
    Vec3<S> T_vec = T_demand;
    if (p_.saturation_limits) {
      const LimitedThrust<S> lim = limitThrustVector(T_demand, p_.tilt_max, tan_tilt_, cos_tilt_, T_lim_min_, T_lim_max_);
      T_vec = lim.T_vec;
      if (lim.tilt_limited) flags |= kTiltLimited;
      if (lim.thrust_limited) flags |= kThrustLimited;
    }
    const Mat3<S> fallback = have_R_d_prev_ ? diag_.R_d : R;
    if (sp.yaw != yaw_) {  // the heading's cos and sin, recomputed only when ψ_d changes
      yaw_ = sp.yaw;
      cos_yaw_ = std::cos(yaw_);
      sin_yaw_ = std::sin(yaw_);
    }
    const DesiredAttitude<S> da = desiredAttitude(T_vec, cos_yaw_, sin_yaw_, fallback, p_.min_thrust);
    if (da.zero_thrust) flags |= kZeroThrustVector;
    if (da.heading_singular) flags |= kHeadingSingular;
    diag_.rho_p = env_p_.rhoFromDecay(E);
    diag_.beta_p = b.beta;
    diag_.z_p = z;
    diag_.s_p = s;
    diag_.T_vec = T_vec;
    diag_.T_vec_demand = T_demand;
    diag_.R_d = da.R_d;
    q_d_ = quatFromRotation(da.R_d);
    desiredRatesInWorld();
    diag_.thrust_cmd = da.zero_thrust ? S(0) : da.thrust;
    diag_.delta_hat_v = eso_v_.estimate();
  }

  void differentiateRd(S dt_p, std::uint32_t& flags) {
    if (!p_.omega_d_feedforward) {
      omega_d_f_.setZero();
      omega_d_dot_f_.setZero();
    } else if (have_R_d_prev_) {
      // log(R_d,prevᵀ R_d) from the quaternions: quat(R_d,prevᵀR_d) = q_d,prev* ⊗ q_d.
      const Vec3<S> raw = rotvecFromQuat(quatError(q_d_prev_, q_d_)) / dt_p;
      const S k = dt_p / (p_.omega_d_filter_s + dt_p);
      const Vec3<S> prev = omega_d_f_;
      omega_d_f_ += k * (raw - omega_d_f_);
      if (clamp(omega_d_f_, p_.omega_d_max)) flags |= kOmegaDClamped;
      const Vec3<S> raw_dot = (omega_d_f_ - prev) / dt_p;
      omega_d_dot_f_ += k * (raw_dot - omega_d_dot_f_);
      if (clamp(omega_d_dot_f_, p_.omega_d_dot_max)) flags |= kOmegaDClamped;
    }
    q_d_prev_ = q_d_;
    have_R_d_prev_ = true;
    diag_.omega_d = omega_d_f_;
    diag_.omega_d_dot = omega_d_dot_f_;
    desiredRatesInWorld();
  }

  // R_d ω_d and R_d ω_d' (held between position ticks, as R_d and ω_d are).
  void desiredRatesInWorld() {
    omega_d_W_ = diag_.R_d * omega_d_f_;
    omega_d_dot_W_ = diag_.R_d * omega_d_dot_f_;
  }

  static bool isDiagonal(const Mat3<S>& m) {
    return m(0, 1) == S(0) && m(0, 2) == S(0) && m(1, 0) == S(0) && m(1, 2) == S(0) && m(2, 0) == S(0) &&
           m(2, 1) == S(0);
  }
  // I v and I⁻¹ v; for a diagonal I the dropped terms are exact zeros, so the result is the same.
  Vec3<S> inertiaTimes(const Vec3<S>& v) const {
    return inertia_diagonal_ ? Vec3<S>(p_.inertia.diagonal().cwiseProduct(v)) : Vec3<S>(p_.inertia * v);
  }
  Vec3<S> inertiaInvTimes(const Vec3<S>& v) const {
    return inertia_diagonal_ ? Vec3<S>(inertia_inv_.diagonal().cwiseProduct(v)) : Vec3<S>(inertia_inv_ * v);
  }

  static bool clamp(Vec3<S>& v, S limit) {
    bool hit = false;
    for (int i = 0; i < 3; ++i) {
      if (v(i) > limit) { v(i) = limit; hit = true; }
      if (v(i) < -limit) { v(i) = -limit; hit = true; }
    }
    return hit;
  }

  void attitudeLawAndAllocate(const VehicleState<S>& x, const Mat3<S>& R, std::uint32_t& flags) {
    const LoopParams<S>& lq = p_.attitude;
    const Vec3<S>& E = clock_q_.E();  // e^{−l t}, shared by ρ_q and β_q
    const PresetSample<S> b = p_.preset_trajectory ? pre_q_.sampleFromDecays(E, clock_q_.F()) : PresetSample<S>{};
    // Attitude error (attitude.hpp) from quaternions, q̃ = q_d* ⊗ q, and R̃ᵀω_d = Rᵀ(R_d ω_d) with
    // R_d ω_d, R_d ω_d' kept from the position tick: no R_dᵀR product, no matrix→quaternion.
    const Vec4<S> q_err = quatError(q_d_, q_unit_);
    const Vec3<S> qv = q_err.template tail<3>();
    const Vec3<S> omega_d_body = R.transpose() * omega_d_W_;
    const Vec3<S> omega_d_dot_body = R.transpose() * omega_d_dot_W_;
    const Vec3<S> omega_err = x.omega_B - omega_d_body;
    const Vec3<S> qv_dot = S(0.5) * (q_err(0) * omega_err + qv.cross(omega_err));  // ½Qω̃
    const S q0_dot = S(-0.5) * qv.dot(omega_err);
    const Vec3<S> z = qv - b.beta, z_dot = qv_dot - b.beta_dot;
    const Vec3<S> s = z_dot + lq.Lambda.cwiseProduct(z);
    const Vec3<S> gyro = x.omega_B.cross(inertiaTimes(x.omega_B));  // ω×Iω, also the next tick's ESO input
    const Vec3<S> f = attitudeDriftFrom(q_err, qv_dot, q0_dot, omega_err, x.omega_B, omega_d_body,
                                        omega_d_dot_body, inertiaInvTimes(gyro));
    const Vec3<S> dh = p_.eso_compensation ? eso_w_.estimate() : Vec3<S>(Vec3<S>::Zero());
    // Q_g⁻¹ in closed form: (q0 I + [v]x)⁻¹ = (q0² I + v vᵀ − q0 [v]x) / (q0 (q0² + |v|²)).
    S q0 = q_err(0);
    if (q0 < p_.q0_min) {
      q0 = p_.q0_min;
      flags |= kQ0Guard;
      ++status_.q0_guard_count;
    }
    // Both applied as vectors: Q x = q̃0 x + q̃_v × x, and Q_g⁻¹ x from the closed form above.
    const Vec3<S> rhs = -f - S(0.5) * (q_err(0) * dh + qv.cross(dh)) + b.beta_ddot -
                        lq.Lambda.cwiseProduct(z_dot) - lq.K.cwiseProduct(s);
    const Vec3<S> Q_inv_rhs = (q0 * q0 * rhs + qv * qv.dot(rhs) - q0 * qv.cross(rhs)) /
                              (q0 * (q0 * q0 + qv.squaredNorm()));
    const Vec3<S> tau = S(2) * inertiaTimes(Q_inv_rhs);
    diag_.rho_q = env_q_.rhoFromDecay(E);
    diag_.beta_q = b.beta;
    diag_.z_q = z;
    diag_.s_q = s;
    diag_.q_err = q_err;
    diag_.delta_hat_w = eso_w_.estimate();
    diag_.torque_cmd = tau;
    if (!((tau - tau).sum() + (diag_.thrust_cmd - diag_.thrust_cmd) == S(0))) {  // not finite: cannot happen with finite input
      flags |= kInvalidInput;
      return;  // keep the previous command
    }
    last_ = alloc_.allocate(diag_.thrust_cmd, tau);
    if (last_.thrust_saturated) flags |= kThrustSaturated;
    if (last_.torque_saturated) flags |= kTorqueSaturated;
    b3_prev_ = R.col(2);
    gyro_prev_ = gyro;
  }

  // Mean rotor thrust over the last dt seconds under the first-order motor model, driven by the
  // command allocated at the previous tick; advances the modelled rotor state to now.
  VecN<S, N> appliedRotorThrust(S dt) {
    const VecN<S, N> cmd = last_.rotor_thrust;
    if (!(tau_eso_ > S(0))) {
      rotor_applied_ = cmd;
      return cmd;
    }
    if (dt != motor_dt_) {  // the factors depend on dt alone: recomputed only when it changes
      motor_dt_ = dt;
      motor_a_ = std::exp(-dt / tau_eso_);
      // ∫ over [0, dt] of cmd + gap·e^{−t/τ}, divided by dt.
      motor_mean_ = tau_eso_ / dt * (S(1) - motor_a_);
    }
    const VecN<S, N> gap = rotor_applied_ - cmd;
    rotor_applied_ = cmd + motor_a_ * gap;
    return cmd + motor_mean_ * gap;
  }

  ControllerParams<S, N> p_{};
  bool params_ok_ = false;
  bool is_reset_ = false;
  Mat3<S> inertia_inv_ = Mat3<S>::Identity();
  bool inertia_diagonal_ = true;  // I and I⁻¹ diagonal (the usual case): products of 3, not 9 terms
  VariableGainEso<S> eso_v_{}, eso_w_{};
  PerformanceEnvelope<S> env_p_{}, env_q_{};
  PresetTrajectory<S> pre_p_{}, pre_q_{};
  DecayClock<S> clock_p_{}, clock_q_{};                  // e^{−lt}, e^{−ct} at t_manoeuvre_p, _q
  Allocator<S, N> alloc_{};
  S T_lim_min_ = S(0), T_lim_max_ = S(0);                // position law's collective thrust limits, N
  S tau_eso_ = S(0);                                     // motor lag of the ESOs' input model, s
  S motor_dt_ = S(-1), motor_a_ = S(0), motor_mean_ = S(0);  // e^{−dt/τ} and the mean's factor for motor_dt_
  S tan_tilt_ = S(1), cos_tilt_ = S(0);                  // of tilt_max (limitThrustVector)
  S yaw_ = S(0), cos_yaw_ = S(1), sin_yaw_ = S(0);       // the heading of the last position tick
  Vec3<S> gyro_prev_ = Vec3<S>::Zero();                  // ω×Iω at the previous tick
  Vec3<S> u_v_int_ = Vec3<S>::Zero();
  S t_int_ = S(0);
  VecN<S, N> rotor_applied_ = VecN<S, N>::Zero();              // modelled rotor thrusts, N
  Vec3<S> b3_prev_ = Vec3<S>::UnitZ();                   // R n at the previous tick
  Vec4<S> q_d_prev_ = Vec4<S>(S(1), S(0), S(0), S(0));  // quat(R_d) at the previous position tick
  bool have_R_d_prev_ = false;
  Vec3<S> omega_d_f_ = Vec3<S>::Zero(), omega_d_dot_f_ = Vec3<S>::Zero();
  Vec4<S> q_d_ = Vec4<S>(S(1), S(0), S(0), S(0));       // quat(R_d), q0 >= 0
  Vec4<S> q_unit_ = Vec4<S>(S(1), S(0), S(0), S(0));    // the measured q_WB normalised, this tick
  Vec3<S> omega_d_W_ = Vec3<S>::Zero(), omega_d_dot_W_ = Vec3<S>::Zero();  // R_d ω_d, R_d ω_d'
  Diagnostics<S> diag_{};
  VehicleState<S> last_valid_{};                         // newest usable measurements
  bool position_was_stale_ = false;                      // re-base the position ESO at the next tick
  AllocationResult<S, N> last_{};
  Status status_{};
};

}  // namespace pregme
