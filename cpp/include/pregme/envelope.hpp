// pregme/envelope.hpp — performance envelope ρ(t) and preset error trajectory β(t), per axis.
//
//   ρ(t) = (ρ0 − ρ∞) e^{−lt} + ρ∞
//   β(t) = β(0) e^{−lt} + (b/c)(1 − e^{−ct}) e^{−lt},  β(0) = ξ̃(0),  b = l ξ̃(0) + ξ̃'(0)
// so that β'(0) = ξ̃'(0): the tracking error starts ON its preset trajectory (z(0) = z'(0) = 0).
// Writing E = e^{−lt}, F = e^{−ct}, A = β(0) + (b/c)(1 − F):
//   β = E·A,   β' = E·(bF − lA),   β'' = E·(l²A − (c + 2l)·bF).
// Lemma: c > |b| / (ρ0 − |ξ̃(0)| − ε)  ⇒  |β(t)| < ρ(t) − ε for all t >= 0.
// t is the time since the start of the manoeuvre; restart() begins a new one (a setpoint step),
// with the configured c or with a c chosen for this manoeuvre (limits.hpp, feasiblePresetRate).
//
// Peak of |β''| over t >= 0 (peakBetaDdot; what the preset asks of the actuators). With
// X = l²A − (c + 2l)bF, β'' = E·X and X' = bF(c + l)², so
//   β''' = E·(bF·K1 − l³A),  K1 = (c + l)² + l(c + 2l).
// β''' = 0 is linear in F (A is affine in F): F* = l³(β(0) + b/c) / (b(K1 + l³/c)). β'' is
// smooth and tends to 0, so max|β''| is |β''(0)| = |l²β(0) − (c + 2l)b| or, when F* ∈ (0, 1),
// |β''(t*)| at t* = −ln(F*)/c (b = 0: β'' = l²β(0)e^{−lt}, peak l²|β(0)|). For ξ̃'(0) = 0 the
// peak is at t = 0: l(c + l)|ξ̃(0)|, growing with c.
// "Disabled" (Baseline III) means β ≡ 0, β' ≡ β'' ≡ 0.
#pragma once

#include <cmath>

#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme {

/// Parameters of one three-axis envelope + preset trajectory. Valid: rho_inf > 0,
/// rho0 > rho_inf, l > 0, c > 0 (per axis).
template <typename S>
struct EnvelopeParams {
  Vec3<S> rho0 = Vec3<S>::Constant(S(1));      ///< ρ0, initial envelope half-width, units of ξ̃
  Vec3<S> rho_inf = Vec3<S>::Constant(S(0.1)); ///< ρ∞, final half-width, units of ξ̃
  Vec3<S> l = Vec3<S>::Constant(S(1));         ///< l, envelope decay rate, 1/s
  Vec3<S> c = Vec3<S>::Constant(S(5));         ///< c, preset trajectory rate, 1/s

  bool valid() const {
    return rho0.allFinite() && rho_inf.allFinite() && l.allFinite() && c.allFinite() &&
           (rho_inf.array() > S(0)).all() && (rho0.array() > rho_inf.array()).all() &&
           (l.array() > S(0)).all() && (c.array() > S(0)).all();
  }
};

/// ρ(t) per axis. Stateless apart from the parameters.
template <typename S>
class PerformanceEnvelope {
 public:
  PerformanceEnvelope() = default;
  explicit PerformanceEnvelope(const EnvelopeParams<S>& p) : p_(p), span_(p.rho0 - p.rho_inf) {}
  void setParams(const EnvelopeParams<S>& p) { p_ = p; span_ = p.rho0 - p.rho_inf; }
  const EnvelopeParams<S>& params() const { return p_; }

  /// ρ(t), t >= 0 seconds since the start of the manoeuvre (negative t is clamped to 0).
  Vec3<S> rho(S t) const { return rhoFromDecay(expDecay(p_.l, t > S(0) ? t : S(0))); }

  /// ρ from E = e^{−l t} per axis (the controller shares E with the preset trajectory).
  Vec3<S> rhoFromDecay(const Vec3<S>& E) const {
    Vec3<S> r;
    for (int i = 0; i < 3; ++i) r(i) = span_(i) * E(i) + p_.rho_inf(i);
    return r;
  }

 private:
  EnvelopeParams<S> p_{};
  Vec3<S> span_ = Vec3<S>::Constant(S(0.9));  // ρ0 − ρ∞
};

/// β(t), β'(t), β''(t) of one manoeuvre.
template <typename S>
struct PresetSample {
  Vec3<S> beta = Vec3<S>::Zero();
  Vec3<S> beta_dot = Vec3<S>::Zero();
  Vec3<S> beta_ddot = Vec3<S>::Zero();
};

/// Preset error trajectory, restartable at a new manoeuvre.
template <typename S>
class PresetTrajectory {
 public:
  PresetTrajectory() = default;
  explicit PresetTrajectory(const EnvelopeParams<S>& p) : p_(p), c_(p.c) { factors(); }
  void setParams(const EnvelopeParams<S>& p) { p_ = p; c_ = p.c; factors(); }
  const EnvelopeParams<S>& params() const { return p_; }

  /// Start a manoeuvre from the error ξ̃(0) and its rate ξ̃'(0), with the configured c.
  void restart(const Vec3<S>& xi0, const Vec3<S>& xi0_dot) { restart(xi0, xi0_dot, p_.c); }

  /// Start a manoeuvre with the rate c (> 0 per axis, 1/s) chosen for it.
  void restart(const Vec3<S>& xi0, const Vec3<S>& xi0_dot, const Vec3<S>& c) {
    beta0_ = xi0;
    b_ = p_.l.cwiseProduct(xi0) + xi0_dot;
    c_ = c;
    factors();
  }

  const Vec3<S>& beta0() const { return beta0_; }
  const Vec3<S>& b() const { return b_; }
  /// c of the current manoeuvre, 1/s.
  const Vec3<S>& c() const { return c_; }

  /// β, β', β'' at t seconds since restart() (negative t is clamped to 0).
  PresetSample<S> sample(S t) const {
    const S tt = t > S(0) ? t : S(0);
    return sampleFromDecays(expDecay(p_.l, tt), expDecay(c_, tt));
  }

  /// The same from E = e^{−l t} and F = e^{−c t} per axis at one t.
  PresetSample<S> sampleFromDecays(const Vec3<S>& Es, const Vec3<S>& Fs) const {
    PresetSample<S> s;
    for (int i = 0; i < 3; ++i) {
      const S E = Es(i), F = Fs(i);
      const S A = beta0_(i) + b_over_c_(i) * (S(1) - F);
      s.beta(i) = E * A;
      s.beta_dot(i) = E * (b_(i) * F - p_.l(i) * A);
      s.beta_ddot(i) = E * (l2_(i) * A - k2b_(i) * F);
    }
    return s;
  }

 private:
  EnvelopeParams<S> p_{};
  Vec3<S> c_ = Vec3<S>::Constant(S(5));
  Vec3<S> beta0_ = Vec3<S>::Zero();
  Vec3<S> b_ = Vec3<S>::Zero();
  void factors() {  // the constant factors of sampleFromDecays, once per manoeuvre
    for (int i = 0; i < 3; ++i) {
      b_over_c_(i) = b_(i) / c_(i);
      l2_(i) = p_.l(i) * p_.l(i);
      k2b_(i) = (c_(i) + S(2) * p_.l(i)) * b_(i);
    }
  }

  Vec3<S> b_over_c_ = Vec3<S>::Zero(), l2_ = Vec3<S>::Ones(), k2b_ = Vec3<S>::Zero();  // b/c, l², (c + 2l)b
};

/// E = e^{−l t} and F = e^{−c t} per axis of a manoeuvre's clock t, advanced with it by
/// multiplication, E ← E·e^{−l Δt}: no exponential per tick once the factors of a Δt are known.
/// The factors of the last two distinct Δt are kept (the position loop's interval alternates
/// between 2 and 3 attitude ticks). Against e^{−l t} with t the exact sum of the Δt, E differs by
/// the rounding of each product and factor: relative error <= k·2ε after k steps (ε the unit
/// roundoff; 4e-12 after 10⁴ ticks in double; E → 0 as k grows, so the absolute error stays
/// below 2ε/(e·l·Δt)). The exponential of the running sum t (t += Δt) it replaces was no closer:
/// that sum's own rounding, up to k·ε·t, enters the exponent times l.
template <typename S>
class DecayClock {
 public:
  /// t = 0 with the rates l and c (per axis, 1/s): E = F = 1.
  void restart(const Vec3<S>& l, const Vec3<S>& c) {
    l_ = l;
    c_ = c;
    E_.setOnes();
    F_.setOnes();
    dt_[0] = dt_[1] = S(-1);
  }
  /// t ← t + dt (dt > 0).
  void advance(S dt) {
    int k = dt == dt_[0] ? 0 : dt == dt_[1] ? 1 : -1;
    if (k < 0) {
      k = next_;
      next_ = 1 - next_;
      dt_[k] = dt;
      fE_[k] = expDecay(l_, dt);
      fF_[k] = expDecay(c_, dt);
    }
    E_ = E_.cwiseProduct(fE_[k]);
    F_ = F_.cwiseProduct(fF_[k]);
  }
  const Vec3<S>& E() const { return E_; }  ///< e^{−l t}
  const Vec3<S>& F() const { return F_; }  ///< e^{−c t}

 private:
  Vec3<S> l_ = Vec3<S>::Ones(), c_ = Vec3<S>::Ones();
  Vec3<S> E_ = Vec3<S>::Ones(), F_ = Vec3<S>::Ones();
  S dt_[2] = {S(-1), S(-1)};
  Vec3<S> fE_[2] = {Vec3<S>::Ones(), Vec3<S>::Ones()}, fF_[2] = {Vec3<S>::Ones(), Vec3<S>::Ones()};
  int next_ = 0;
};

/// max over t >= 0 of |β''(t)| for one axis (header comment), l > 0, c > 0.
template <typename S>
S peakBetaDdot(S beta0, S b, S l, S c) {
  const S at0 = std::fabs(l * l * beta0 - (c + S(2) * l) * b);
  if (b == S(0)) return at0;
  const S l3 = l * l * l;
  const S K1 = (c + l) * (c + l) + l * (c + S(2) * l);
  const S F = l3 * (beta0 + b / c) / (b * (K1 + l3 / c));
  if (!(F > S(0) && F < S(1))) return at0;
  const S t = -std::log(F) / c;
  const S A = beta0 + (b / c) * (S(1) - F);
  const S at_t = std::fabs(std::exp(-l * t) * (l * l * A - (c + S(2) * l) * b * F));
  return at_t > at0 ? at_t : at0;
}

}  // namespace pregme
