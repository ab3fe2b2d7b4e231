// pregme/limits.hpp — the actuator limits seen by the position loop: the thrust-vector limit
// (tilt and collective thrust) and the feasible preset rate c chosen at each manoeuvre (re)start.
//
// Conventions: types.hpp (NED, n = e3 down). T_vec is the force the rotors must produce, world
// frame, N; at hover T_vec = m g e3, so its vertical part v = T_vec·e3 > 0 holds the vehicle up and
// its tilt is the angle between T_vec and e3.
//
// Thrust-vector limit (limitThrustVector), a continuous map, applied to the law's T_vec before
// R_d is built, with h = T_vec − v e3 the horizontal part:
//   v ← max(v, T_min);  if v < |h|/tan θ_max: v ← min(|h|/tan θ_max, T_max cos θ_max)
//       (the vertical part is raised to what holds the tilt at θ_max, up to the cone's edge at
//       T_max: altitude is not traded for a horizontal demand, a descent is slowed instead);
//   v ← min(v, T_max);  h ← h · min(1, h_max/|h|),  h_max = min(v tan θ_max, √(T_max² − v²)).
// So ‖T_vec‖ ∈ [T_min, T_max] and tilt <= θ_max. (Keeping the vertical demand and cutting only h,
// as a velocity-cascade position controller does, let Baseline III's 1.39 m step from rest drop
// at low thrust with a 45° cap and diverge in the MuJoCo setpoint test; this form flies it.)
// T_max is a share of Σ f_max (thrust_max_share < 1 leaves every rotor room for roll/pitch
// torque; the allocation still puts attitude before thrust, allocation.hpp).
//
// Feasible preset rate (feasiblePresetRate), at every restart of the position preset trajectory.
// The position law at t = 0 has z = z' = s = 0, so its whole demand is the feed-forward
//   T_vec/m = w0 − β''(t),   w0 = g e3 + Δ̂_v − p_d''  (held at the restart's values),
// plus feedback that starts at zero. Per axis |β''_i(t)| <= B_i(c_i) = peakBetaDdot(...)
// (envelope.hpp); with the box |β''_i| <= B_i the worst cases are (conservative: all axes at their
// peaks together, triangle inequalities):
//   (1) thrust:    ‖B‖ <= κ (T_max/m − ‖w0‖)
//   (2) floor:     B_z <= κ (w0_z − T_min/m)
//   (3) tilt:      |w0_xy| + ‖B_xy‖ <= κ tan θ_max (w0_z − B_z)
// κ = accel_share ∈ (0, 1]: the share of the headroom the preset may use (the rest is left to the
// feedback and the observer). Further:
//   (4) attitude:  at t = 0 the desired attitude jumps to R_d(T_vec(0)) (T_vec(0) through the limit
//       above); its error to the measured R, q̃ = quat(R_d(0)ᵀR), must satisfy
//       |q̃_v,i| <= κ_q ρ0_q,i (κ_q = attitude_share), so that the restarted attitude envelope
//       (controller.hpp) holds it (checked only when attitude_rho0 is given, i.e. it restarts).
//   (5) motor lag: c_i τ_m <= lag_rate. The preset's acceleration has the time scale 1/c; rotors
//       with a first-order lag τ_m deliver a demand changing at rate c late by about τ_m, an error
//       of about c τ_m of the demand; lag_rate (default 0.25) bounds that share.
//   (6) envelope (the Lemma, envelope.hpp): c_i >= c_min,i = |b_i| / (ρ0_i − |ξ̃_i(0)| − μ ρ∞_i),
//       μ = envelope_margin ∈ (0, 1); this is a lower bound, everything above is an upper one.
// Rule: c_i(k) = max(c_min,i, min(k c_cfg,i, lag_rate/τ_m)), the largest k ∈ [0, 1] with (1)-(4)
// (k = 1 if it passes; else bisection, 30 halvings: the peak grows with c, exactly so for
// ξ̃'(0) = 0 where B = l(c + l)|ξ̃(0)|). If even k = 0 fails, c = c_min (the envelope's promise
// before the actuators' comfort) and `feasible` is false. If ρ0_i <= |ξ̃_i(0)| + μ ρ∞_i the
// envelope cannot hold (the controller flags it) and c_min,i = c_cfg,i.
// The configured c is therefore an upper bound; with the switch off the paper's fixed c is used.
// envelope_bound = false (ControllerParams::envelope_shaping off, an ablation): the envelope does
// not enter the rule: no lower bound (6) (c_min = the floor 1e-3 c_cfg) and no attitude check (4);
// c then comes from the actuators' bounds (1)-(3), (5) alone.
#pragma once

#include <cmath>

#include "pregme/attitude.hpp"
#include "pregme/envelope.hpp"
#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme {

/// Result of limitThrustVector().
template <typename S>
struct LimitedThrust {
  Vec3<S> T_vec = Vec3<S>::Zero();  ///< limited force vector, world, N
  bool tilt_limited = false;        ///< the horizontal part was cut by the tilt limit
  bool thrust_limited = false;      ///< the vertical part or the magnitude was cut by T_min/T_max
};

/// The thrust-vector limit of the header comment. tilt_max ∈ (0, π/2] rad, 0 <= T_min < T_max, N.
/// tan_tilt and cos_tilt are tan and cos of tilt_max (the controller computes them once).
template <typename S>
LimitedThrust<S> limitThrustVector(const Vec3<S>& T_vec, S tilt_max, S tan_tilt_max, S cos_tilt_max,
                                   S T_min, S T_max) {
  LimitedThrust<S> out;
  S v = T_vec(2);
  Vec3<S> h(T_vec(0), T_vec(1), S(0));
  const S hn = h.norm();
  const bool has_tilt_limit = tilt_max < S(1.5707963);
  const S tan_tilt = has_tilt_limit ? tan_tilt_max : S(1);
  if (v < T_min) { v = T_min; out.thrust_limited = true; }
  if (has_tilt_limit && v < hn / tan_tilt) {
    v = std::fmin(hn / tan_tilt, T_max * cos_tilt_max);
    out.tilt_limited = true;
  }
  if (v > T_max) { v = T_max; out.thrust_limited = true; }
  const S h_tilt = has_tilt_limit ? v * tan_tilt : S(1e30);
  const S h_thrust = std::sqrt(std::fmax(S(0), T_max * T_max - v * v));
  const S h_max = std::fmin(h_tilt, h_thrust);
  if (hn > h_max) {
    h *= h_max / hn;
    if (h_tilt <= h_thrust) out.tilt_limited = true; else out.thrust_limited = true;
  }
  out.T_vec = Vec3<S>(h(0), h(1), v);
  return out;
}

template <typename S>
LimitedThrust<S> limitThrustVector(const Vec3<S>& T_vec, S tilt_max, S T_min, S T_max) {
  return limitThrustVector(T_vec, tilt_max, S(std::tan(tilt_max)), S(std::cos(tilt_max)), T_min, T_max);
}

/// Inputs of feasiblePresetRate() (header comment), all per position axis where a Vec3.
template <typename S>
struct PresetFeasibilityInput {
  Vec3<S> xi0 = Vec3<S>::Zero(), xi0_dot = Vec3<S>::Zero();  ///< ξ̃(0) (m), ξ̃'(0) (m/s)
  EnvelopeParams<S> envelope{};     ///< position ρ0, ρ∞, l and the configured c (upper bound)
  Vec3<S> w0 = Vec3<S>::Zero();     ///< g e3 + Δ̂_v − p_d'', m/s²
  S mass = S(1);                    ///< kg
  S T_min = S(0), T_max = S(1);     ///< collective thrust limits of the position law, N
  S tilt_max = S(0.785398);         ///< rad, (0, π/2]
  S motor_time_constant = S(0);     ///< τ_m, s (0: constraint (5) off)
  S accel_share = S(0.5);           ///< κ ∈ (0, 1]
  S attitude_share = S(0.5);        ///< κ_q ∈ (0, 1)
  S lag_rate = S(0.25);             ///< max c τ_m, > 0
  S envelope_margin = S(0.5);       ///< μ ∈ (0, 1)
  bool check_attitude = false;      ///< constraint (4) on (the attitude envelope restarts)
  bool envelope_bound = true;       ///< constraint (6) on (false: the envelope does not bound c)
  Vec3<S> attitude_rho0 = Vec3<S>::Constant(S(0.4));  ///< ρ0_q
  Mat3<S> R = Mat3<S>::Identity();  ///< measured attitude at the restart
  Mat3<S> R_fallback = Mat3<S>::Identity();  ///< for desiredAttitude's guards
  S yaw = S(0);                     ///< ψ_d, rad
  S min_thrust = S(1e-3);           ///< desiredAttitude's zero-thrust threshold, N
};

/// Output of feasiblePresetRate().
template <typename S>
struct PresetRate {
  Vec3<S> c = Vec3<S>::Zero();      ///< chosen c per axis, 1/s
  Vec3<S> peak_accel = Vec3<S>::Zero();  ///< B_i(c_i) = max|β''_i|, m/s²
  bool feasible = true;             ///< constraints (1)-(4) hold at the chosen c
};

namespace detail {

template <typename S>
bool presetFeasible(const PresetFeasibilityInput<S>& in, const Vec3<S>& c, Vec3<S>& B) {
  const Vec3<S> b = in.envelope.l.cwiseProduct(in.xi0) + in.xi0_dot;
  for (int i = 0; i < 3; ++i) B(i) = peakBetaDdot(in.xi0(i), b(i), in.envelope.l(i), c(i));
  const S k = in.accel_share;
  const Vec3<S>& w0 = in.w0;
  const S w0_xy = std::hypot(w0(0), w0(1)), B_xy = std::hypot(B(0), B(1));
  if (B.norm() > k * (in.T_max / in.mass - w0.norm())) return false;                 // (1)
  if (B(2) > k * (w0(2) - in.T_min / in.mass)) return false;                          // (2)
  if (in.tilt_max < S(1.5707963) &&
      w0_xy + B_xy > k * std::tan(in.tilt_max) * (w0(2) - B(2))) return false;        // (3)
  if (in.check_attitude) {                                                            // (4)
    PresetTrajectory<S> pre(in.envelope);
    pre.restart(in.xi0, in.xi0_dot, c);
    const Vec3<S> T0 = in.mass * (w0 - pre.sample(S(0)).beta_ddot);
    const LimitedThrust<S> lim = limitThrustVector(T0, in.tilt_max, in.T_min, in.T_max);
    const DesiredAttitude<S> da = desiredAttitude(lim.T_vec, in.yaw, in.R_fallback, in.min_thrust);
    const Vec4<S> q = quatFromRotation(Mat3<S>(da.R_d.transpose() * in.R));
    for (int i = 0; i < 3; ++i)
      if (std::fabs(q(1 + i)) > in.attitude_share * in.attitude_rho0(i)) return false;
  }
  return true;
}

}  // namespace detail

/// The feasible-c rule of the header comment.
template <typename S>
PresetRate<S> feasiblePresetRate(const PresetFeasibilityInput<S>& in) {
  const EnvelopeParams<S>& e = in.envelope;
  const Vec3<S> b = e.l.cwiseProduct(in.xi0) + in.xi0_dot;
  Vec3<S> c_min, c_max;
  for (int i = 0; i < 3; ++i) {
    const S room = e.rho0(i) - std::fabs(in.xi0(i)) - in.envelope_margin * e.rho_inf(i);
    c_max(i) = e.c(i);
    if (in.motor_time_constant > S(0)) c_max(i) = std::fmin(c_max(i), in.lag_rate / in.motor_time_constant);
    c_min(i) = !in.envelope_bound ? S(0) : room > S(0) ? std::fabs(b(i)) / room : e.c(i);
    // c must stay > 0 (a step of zero size: any c works; keep a small floor of the configured one).
    c_min(i) = std::fmax(c_min(i), S(1e-3) * e.c(i));
  }
  auto c_of = [&](S k) {
    Vec3<S> c;
    for (int i = 0; i < 3; ++i) c(i) = std::fmax(c_min(i), k * c_max(i));
    return c;
  };
  PresetRate<S> out;
  if (detail::presetFeasible(in, c_of(S(1)), out.peak_accel)) {
    out.c = c_of(S(1));
    return out;
  }
  if (!detail::presetFeasible(in, c_of(S(0)), out.peak_accel)) {
    out.c = c_of(S(0));
    out.feasible = false;
    return out;
  }
  S lo = S(0), hi = S(1);  // feasible at lo, not at hi
  Vec3<S> B;
  for (int it = 0; it < 30; ++it) {
    const S mid = S(0.5) * (lo + hi);
    if (detail::presetFeasible(in, c_of(mid), B)) lo = mid; else hi = mid;
  }
  out.c = c_of(lo);
  (void)detail::presetFeasible(in, out.c, out.peak_accel);
  return out;
}

}  // namespace pregme
