// pregme/flight/observers.hpp — the observers of the public flight code's reading of PreGME
// (reference/pregme-public-flight-code.md §1 "CESO", §2 "ESO on angular rate").
//
// Gain function with an error clamp (the core's g with a = L, w = c1, d = c2, eso.hpp):
//   G(e; L) = L · ē (e^ē + e^−ē) / (c1 (e^ē + e^−ē) + c2) = L · g(ē; w = c1, d = c2),
//   ē = clamp(e, −e_max, e_max) (e_max = 20), G = 0 for non-finite e or L.
// Slopes: 2L/(2c1 + c2) for small errors, L/c1 for large ones; |G| <= L·e_max/c1.
//
// Both observers integrate with FORWARD Euler (as the flight code does), unlike the core's implicit
// scheme. Forward Euler needs dt·G'(e)/ε < 2; the shipped gains give dt·G'/ε <= 1e-2 at 100-250 Hz.
//
// Cascade ESO (position, per axis): stage 1 estimates the velocity from the measured position,
// stage 2 is the paper's ESO on that estimate. Update order (one call):
//   stage 1:  v̂ = G(p − ξ1; L1)/ε,        ξ1 += v̂ · dt
//   stage 2:  Δ̂ = G(v̂ − ξ2; L2)/ε,        ξ2 += (Δ̂ + u) · dt      (uses stage 1's NEW v̂)
// After reset() the first call sets ξ1 := p (so v̂ = 0 on it); ξ2 starts at 0.
// Rate ESO (attitude, per axis, single stage):
//   δ̂ = G(ω − ξ; L)/ε,  ξ += (δ̂ + u)·dt,  then δ̂ := clamp(δ̂, ±delta_max) (20 rad/s²).
// After reset() the first call sets ξ := ω.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/eso.hpp"
#include "pregme/types.hpp"

namespace pregme::flight {

/// Clamped gain function G(e; L) (see the header comment). c1 > 0, c2 >= 0, e_max > 0.
template <typename S>
S clampedGain(S e, S L, S c1, S c2, S e_max = S(20)) {
  if (!std::isfinite(e) || !std::isfinite(L)) return S(0);
  const S eb = std::clamp(e, -e_max, e_max);
  // Denominator c1(e^ē + e^−ē) + c2 >= 2c1; the flight code's |den| < 1e-6 guard, in its scale.
  if (!(S(2) * c1 + c2 >= S(1e-6))) return S(0);
  return L * gainFunction(eb, c1, c2, ObserverGain::kVariable);
}

/// Shape and gains shared by the flight observers. Valid: L >= 0, c1 >= 1e-6, c2 >= 1e-6, eps > 0.
template <typename S>
struct FlightEsoShape {
  S c1 = S(0.3);     ///< w of the core's g, dimensionless
  S c2 = S(0.5);     ///< d of the core's g, dimensionless
  S eps = S(1);      ///< ε (the flight code floors it at 1e-4 position, 1e-3 attitude)
  S e_max = S(20);   ///< error clamp of G, units of the observed state
};

/// Two-stage cascade ESO on the measured position, three axes.
template <typename S>
class CascadeEso {
 public:
  void configure(const Vec3<S>& L1, const Vec3<S>& L2, const FlightEsoShape<S>& shape) {
    L1_ = L1.cwiseMax(S(0));
    L2_ = L2.cwiseMax(S(0));
    sh_ = shape;
    sh_.c1 = std::max(sh_.c1, S(1e-6));
    sh_.c2 = std::max(sh_.c2, S(1e-6));
    sh_.eps = std::fabs(sh_.eps) > S(1e-4) ? sh_.eps : S(1e-4);
  }

  /// ξ1 undefined (set from the next measurement), ξ2 = v̂ = Δ̂ = 0.
  void reset() {
    started_ = false;
    xi1_.setZero();
    xi2_.setZero();
    v_hat_.setZero();
    delta_hat_.setZero();
  }

  /// One step with the measured position p (m) and the input u (m/s²) applied over dt (s).
  /// dt is clamped to [0.001, 0.04] s; non-finite input changes nothing and returns false.
  bool update(const Vec3<S>& p, const Vec3<S>& u, S dt) {
    if (!p.allFinite() || !u.allFinite() || !std::isfinite(dt)) return false;
    dt = std::clamp(dt, S(0.001), S(0.04));
    if (!started_) {
      xi1_ = p;
      started_ = true;
    }
    for (int i = 0; i < 3; ++i) {
      v_hat_(i) = clampedGain(p(i) - xi1_(i), L1_(i), sh_.c1, sh_.c2, sh_.e_max) / sh_.eps;
      xi1_(i) += v_hat_(i) * dt;
      delta_hat_(i) = clampedGain(v_hat_(i) - xi2_(i), L2_(i), sh_.c1, sh_.c2, sh_.e_max) / sh_.eps;
      xi2_(i) += (delta_hat_(i) + u(i)) * dt;
    }
    return true;
  }

  /// Re-base after an outage: ξ1 moves with the measured position change dp (m) over it, so the
  /// next update gives what it would have given had the position not moved (no v̂ or Δ̂ jump).
  void shift(const Vec3<S>& dp) {
    if (started_ && dp.allFinite()) xi1_ += dp;
  }

  const Vec3<S>& velocityEstimate() const { return v_hat_; }     ///< v̂, m/s
  const Vec3<S>& estimate() const { return delta_hat_; }         ///< Δ̂, m/s²
  const Vec3<S>& stage1State() const { return xi1_; }            ///< ξ1, m
  const Vec3<S>& stage2State() const { return xi2_; }            ///< ξ2, m/s
  bool started() const { return started_; }

 private:
  Vec3<S> L1_ = Vec3<S>::Zero(), L2_ = Vec3<S>::Zero();
  FlightEsoShape<S> sh_{};
  bool started_ = false;
  Vec3<S> xi1_ = Vec3<S>::Zero(), xi2_ = Vec3<S>::Zero();
  Vec3<S> v_hat_ = Vec3<S>::Zero(), delta_hat_ = Vec3<S>::Zero();
};

/// Single-stage ESO on the measured body rate, three axes, with the estimate clamp.
template <typename S>
class RateEso {
 public:
  void configure(const Vec3<S>& L, const FlightEsoShape<S>& shape, S delta_max = S(20)) {
    L_ = L.cwiseMax(S(0));
    sh_ = shape;
    sh_.c1 = std::max(sh_.c1, S(1e-6));
    sh_.c2 = std::max(sh_.c2, S(1e-6));
    sh_.eps = std::max(sh_.eps, S(1e-3));
    delta_max_ = delta_max;
  }

  void reset() {
    started_ = false;
    xi_.setZero();
    delta_hat_.setZero();
  }

  /// One step with the measured rate ω (rad/s) and the input u (rad/s²) of this cycle.
  bool update(const Vec3<S>& omega, const Vec3<S>& u, S dt) {
    if (!omega.allFinite() || !u.allFinite() || !std::isfinite(dt) || !(dt > S(0))) return false;
    if (!started_) {
      xi_ = omega;
      started_ = true;
    }
    for (int i = 0; i < 3; ++i) {
      const S d = clampedGain(omega(i) - xi_(i), L_(i), sh_.c1, sh_.c2, sh_.e_max) / sh_.eps;
      xi_(i) += (d + u(i)) * dt;
      delta_hat_(i) = std::clamp(d, -delta_max_, delta_max_);
    }
    return true;
  }

  /// Re-base after an outage: ξ moves with the measured rate change dw (rad/s) over it (as shift
  /// of CascadeEso: no δ̂ jump).
  void shift(const Vec3<S>& dw) {
    if (started_ && dw.allFinite()) xi_ += dw;
  }

  const Vec3<S>& estimate() const { return delta_hat_; }  ///< δ̂, rad/s²
  const Vec3<S>& state() const { return xi_; }            ///< ξ, rad/s
  bool started() const { return started_; }

 private:
  Vec3<S> L_ = Vec3<S>::Zero();
  FlightEsoShape<S> sh_{};
  S delta_max_ = S(20);
  bool started_ = false;
  Vec3<S> xi_ = Vec3<S>::Zero(), delta_hat_ = Vec3<S>::Zero();
};

}  // namespace pregme::flight
