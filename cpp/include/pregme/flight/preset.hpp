// pregme/flight/preset.hpp — the flight code's weighted preset error trajectory, per axis
// (reference/pregme-public-flight-code.md §1 "Preset error trajectory", §2 "Preset").
//
// The trajectory itself is the core's (envelope.hpp, PresetTrajectory):
//   β(t) = β0 e^{−lt} + (b/c)(1 − e^{−ct}) e^{−lt},  with β0 = w·e(0), b = l·β0 + w·ė(0),
// so β(0) = w e(0) and β'(0) = w ė(0). What differs from the paper:
//  * the start weight w (0.1) instead of 1;
//  * c is not a constant: it is recomputed at each restart, per axis, as c = |b|/c_div + eps
//    (c_div = 2 for position, 0.1 for attitude);
//  * the law uses k·β, k·β', k·β'' (k = 0 switches the preset off);
//  * restart rule: an axis restarts (t_i = 0, e0 and ė0 latched again) when its setpoint moved by
//    at least eps since the previous cycle (position), or — attitude — all axes restart when any
//    component of the setpoint quaternion's vector part moved by at least eps. A slowly ramping
//    setpoint never restarts it. The first cycle after reset() always restarts.
#pragma once

#include <cmath>

#include "pregme/envelope.hpp"
#include "pregme/types.hpp"

namespace pregme::flight {

/// Parameters. Valid: l > 0, w finite, eps > 0, c_div > 0, k finite.
template <typename S>
struct WeightedPresetParams {
  Vec3<S> l = Vec3<S>::Constant(S(1));  ///< decay rate, 1/s
  S w = S(0.1);                         ///< start weight: β(0) = w e(0)
  S eps = S(0.05);                      ///< restart threshold (units of the setpoint) and c offset (1/s)
  S k = S(1);                           ///< weight of β in the law (0: off)
  S c_div = S(2);                       ///< c = |b|/c_div + eps (2 position, 0.1 attitude)
  bool restart_all_axes = false;        ///< attitude: a step on any axis restarts all three
};

/// β, β', β'' already multiplied by k, plus the unweighted β for logging.
template <typename S>
struct WeightedPresetSample {
  Vec3<S> k_beta = Vec3<S>::Zero(), k_beta_dot = Vec3<S>::Zero(), k_beta_ddot = Vec3<S>::Zero();
  Vec3<S> beta = Vec3<S>::Zero();
};

template <typename S>
class WeightedPreset {
 public:
  void configure(const WeightedPresetParams<S>& p) {
    p_ = p;
    env_.l = p.l;
    env_.c = Vec3<S>::Constant(p.eps);
    traj_.setParams(env_);
    reset();
  }
  const WeightedPresetParams<S>& params() const { return p_; }

  /// Forget the previous setpoint: the next step() restarts every axis.
  void reset() { have_last_ = false; t_.setZero(); }

  /// One cycle: the current error e, its rate e_dot and the setpoint sp (whose steps restart it),
  /// dt seconds after the previous cycle. Returns the k-weighted β, β', β''.
  WeightedPresetSample<S> step(const Vec3<S>& e, const Vec3<S>& e_dot, const Vec3<S>& sp, S dt) {
    bool restart[3] = {!have_last_, !have_last_, !have_last_};
    if (have_last_) {
      for (int i = 0; i < 3; ++i) restart[i] = std::fabs(sp(i) - sp_last_(i)) >= p_.eps;
      if (p_.restart_all_axes && (restart[0] || restart[1] || restart[2]))
        restart[0] = restart[1] = restart[2] = true;
    }
    sp_last_ = sp;
    have_last_ = true;
    Vec3<S> beta0 = traj_.beta0(), b = traj_.b();
    bool any = false;
    for (int i = 0; i < 3; ++i) {
      if (restart[i]) {
        beta0(i) = p_.w * e(i);
        b(i) = p_.l(i) * beta0(i) + p_.w * e_dot(i);
        env_.c(i) = std::fabs(b(i)) / p_.c_div + p_.eps;
        t_(i) = S(0);
        any = true;
      } else {
        t_(i) += dt;
      }
    }
    if (any) {
      traj_.setParams(env_);
      // The core's restart takes (β0, β0'), b = l β0 + β0': pass β0' = b − l β0 per axis.
      traj_.restart(beta0, b - p_.l.cwiseProduct(beta0));
    }
    WeightedPresetSample<S> out;
    for (int i = 0; i < 3; ++i) {
      const PresetSample<S> s = traj_.sample(t_(i));
      out.beta(i) = s.beta(i);
      out.k_beta(i) = p_.k * s.beta(i);
      out.k_beta_dot(i) = p_.k * s.beta_dot(i);
      out.k_beta_ddot(i) = p_.k * s.beta_ddot(i);
    }
    return out;
  }

  const Vec3<S>& time() const { return t_; }        ///< t_i since each axis' restart, s
  const Vec3<S>& c() const { return env_.c; }       ///< c_i of the current trajectory, 1/s
  const Vec3<S>& b() const { return traj_.b(); }    ///< b_i
  const Vec3<S>& beta0() const { return traj_.beta0(); }

 private:
  WeightedPresetParams<S> p_{};
  EnvelopeParams<S> env_{};
  PresetTrajectory<S> traj_{};
  Vec3<S> t_ = Vec3<S>::Zero();
  Vec3<S> sp_last_ = Vec3<S>::Zero();
  bool have_last_ = false;
};

}  // namespace pregme::flight
