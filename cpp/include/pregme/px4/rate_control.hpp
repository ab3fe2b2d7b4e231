// pregme/px4/rate_control.hpp — PX4 v1.13 body-rate PID (reference/px4-v1.13-cascade.md §3,
// RateControl.cpp): u = P∘e + i - D∘ω̇ + FF∘ω_sp with D on the measured (filtered) angular
// acceleration, and the integrator frozen in the direction of actuator saturation.
//
// Units: rates rad/s, angular acceleration rad/s², u normalised torque (the mixer clamps it to
// [-1, 1]). Gains are the ideal-form products K·P, K·I, K·D. Templated on the scalar.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/types.hpp"

namespace pregme::px4 {

template <typename S>
struct RateControlParams {
  Vec3<S> p{S(0.15), S(0.15), S(0.2)};     ///< MC_*RATE_K · MC_*RATE_P [1 per rad/s]
  Vec3<S> i{S(0.2), S(0.2), S(0.1)};       ///< MC_*RATE_K · MC_*RATE_I [1 per rad]
  Vec3<S> d{S(0.003), S(0.003), S(0.0)};   ///< MC_*RATE_K · MC_*RATE_D [1 per rad/s²]
  Vec3<S> ff{S(0), S(0), S(0)};            ///< MC_*RATE_FF [1 per rad/s]
  Vec3<S> int_lim{S(0.3), S(0.3), S(0.3)}; ///< MC_RR/PR/YR_INT_LIM [-]
};

template <typename S>
class RateControl {
 public:
  explicit RateControl(const RateControlParams<S>& p = {}) : p_(p) {}
  void setParams(const RateControlParams<S>& p) { p_ = p; }
  const RateControlParams<S>& params() const { return p_; }

  void reset() { int_.setZero(); sat_pos_.fill(false); sat_neg_.fill(false); }

  /// Saturation of the previous allocation, per axis: positive / negative torque not achieved.
  void setSaturation(const Eigen::Matrix<bool, 3, 1>& pos, const Eigen::Matrix<bool, 3, 1>& neg) {
    sat_pos_ = pos;
    sat_neg_ = neg;
  }

  /// Normalised torque. The integrator runs only when `landed` is false.
  Vec3<S> update(const Vec3<S>& rate, const Vec3<S>& rate_sp, const Vec3<S>& ang_accel, S dt, bool landed) {
    const Vec3<S> e = rate_sp - rate;
    const Vec3<S> u = p_.p.cwiseProduct(e) + int_ - p_.d.cwiseProduct(ang_accel) + p_.ff.cwiseProduct(rate_sp);
    if (!landed) updateIntegral(e, dt);
    return u;
  }

  const Vec3<S>& integral() const { return int_; }

 private:
  void updateIntegral(Vec3<S> e, S dt) {
    const S rad400 = S(400.0 * M_PI / 180.0);
    for (int k = 0; k < 3; ++k) {
      // Do not wind further into a saturated direction.
      if (sat_pos_(k)) e(k) = std::min(e(k), S(0));
      if (sat_neg_(k)) e(k) = std::max(e(k), S(0));
      // Less integration for large errors (PX4: protects against windup in flips).
      const S r = e(k) / rad400;
      const S factor = std::max(S(0), S(1) - r * r);
      const S next = int_(k) + factor * p_.i(k) * e(k) * dt;
      if (std::isfinite(next)) int_(k) = std::clamp(next, -p_.int_lim(k), p_.int_lim(k));
    }
  }

  RateControlParams<S> p_;
  Vec3<S> int_{Vec3<S>::Zero()};
  Eigen::Matrix<bool, 3, 1> sat_pos_{Eigen::Matrix<bool, 3, 1>::Constant(false)};
  Eigen::Matrix<bool, 3, 1> sat_neg_{Eigen::Matrix<bool, 3, 1>::Constant(false)};
};

}  // namespace pregme::px4
