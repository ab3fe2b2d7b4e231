// pregme/eso.hpp — the variable-gain extended state observer (ESO), three axes at once.
//
// Model per axis i:  x_i' = Δ_i + u_i,  x measured, u known, Δ unknown (the coupling).
// Observer (paper Sec. II-B):  h' = α g(e)/ε + u,  e = x − h,  Δ̂ = α g(e)/ε,  h(0) = x(0),
//   variable gain   g(e) = (eᵉ + e⁻ᵉ) / (w(eᵉ + e⁻ᵉ) + d) · e = e / (w + (d/2)·sech(e)),
//   linear gain     g(e) = e / w   (ObserverGain::kLinear, the "gme-linear" peer).
// The linear gain is the slope the variable gain reaches for LARGE |e| (sech e → 0), so the
// linear observer has the variable one's large-error bandwidth α/(εw) everywhere; the
// variable gain's small-error bandwidth is α g'(0)/ε = α/(ε(w + d/2)), (1 + d/(2w)) times slower.
//
// Overflow: g is evaluated through sech(e) = 2e^{−|e|}/(1 + e^{−2|e|}), which only ever
// exponentiates a non-positive number, so any finite |e| is safe (g(1e3) = 1e3/w exactly).
//
// Discretisation (explicit dt, varying dt allowed): backward (implicit) Euler on the observer
// error. With the previous state h and the input u applied over the last interval,
//   h⁻ = h + dt·u,  e⁻ = x_k − h⁻,   solve  e + κ g(e) = e⁻  for e,  κ = dt·α/ε,
//   Δ̂ = α g(e)/ε (= (e⁻ − e)/dt),  h = x_k − e.
// g is odd and strictly increasing, so the scalar equation has exactly one root, between 0 and
// e⁻; it is found by a bracketed Newton iteration (fixed maximum count, no allocation). The
// scheme is unconditionally stable — unlike forward Euler, which needs κ·g'(e) < 2 (and g' peaks
// near 1.37/w at |e| ≈ 3.7 for w = 0.5, d = 5) — and it keeps Δ̂ bounded by |e⁻|/dt.
#pragma once

#include <cmath>
#include <limits>

#include "pregme/types.hpp"

namespace pregme {

/// Which observer gain function g(e) to use.
enum class ObserverGain : int {
  kVariable = 0,  ///< the paper's g(e) = e / (w + (d/2) sech e)
  kLinear = 1,    ///< g(e) = e / w: fixed gain equal to the variable gain's large-error slope
};

/// Parameters of one three-axis ESO. Valid ranges: alpha > 0, 0 < eps < 1, w > 0, d >= 0.
template <typename S>
struct EsoParams {
  Vec3<S> alpha = Vec3<S>::Constant(S(1));   ///< α, per axis, 1/s (Δ̂ has units of x/s)
  Vec3<S> eps = Vec3<S>::Constant(S(0.5));   ///< ε ∈ (0, 1), per axis, dimensionless
  S w = S(0.5);                              ///< w > 0, gain-function shape, dimensionless
  S d = S(5);                                ///< d >= 0, gain-function shape, dimensionless
  ObserverGain gain = ObserverGain::kVariable;

  bool valid() const {
    return alpha.allFinite() && eps.allFinite() && (alpha.array() > S(0)).all() &&
           (eps.array() > S(0)).all() && (eps.array() < S(1)).all() && std::isfinite(w) &&
           w > S(0) && std::isfinite(d) && d >= S(0);
  }
};

/// sech(e) = 1/cosh(e) without overflow for any finite e.
template <typename S>
S sech(S e) {
  const S a = std::exp(-std::fabs(e));
  return S(2) * a / (S(1) + a * a);
}

/// The gain function g(e) (see the header comment), overflow-free.
template <typename S>
S gainFunction(S e, S w, S d, ObserverGain gain) {
  if (gain == ObserverGain::kLinear) return e / w;
  return e / (w + S(0.5) * d * sech(e));
}

/// dg/de, analytic, overflow-free.
template <typename S>
S gainFunctionSlope(S e, S w, S d, ObserverGain gain) {
  if (gain == ObserverGain::kLinear) return S(1) / w;
  const S se = sech(e);
  const S den = w + S(0.5) * d * se;
  // d/de [e/den] = (den − e·den')/den², den' = −(d/2) sech e tanh e
  return (den + S(0.5) * d * se * std::tanh(e) * e) / (den * den);
}

/// g(e) and dg/de together, from one exponential (the solver's inner loop).
/// With a = e^{−|e|}: sech e = 2a/(1 + a²) and tanh(e)·e = |e|·(1 − a²)/(1 + a²).
template <typename S>
struct GainAndSlope {
  S g, slope;
};

/// gainAndSlope() with a = e^{−|e|} given (the observer updates it from its last value).
template <typename S>
GainAndSlope<S> gainAndSlopeFromDecay(S e, S a, S w, S d) {
  const S ae = std::fabs(e);
  const S inv = S(1) / (S(1) + a * a);
  const S half_d_sech = d * a * inv;           // (d/2)·sech e
  const S den = w + half_d_sech;
  const S g = e / den;
  const S tanh_e_e = ae * (S(1) - a * a) * inv;  // tanh(e)·e >= 0
  return {g, (S(1) + half_d_sech * tanh_e_e / den) / den};
}

template <typename S>
GainAndSlope<S> gainAndSlope(S e, S w, S d) {
  return gainAndSlopeFromDecay(e, S(std::exp(-std::fabs(e))), w, d);
}

/// An upper bound of |g''(e)| over all e (0 for the linear gain), for the solver's stopping
/// rule. g'' is odd, smooth and decays like sech e, so its maximum lies in |e| < 40: it is taken
/// from central differences (step 0.01) of the analytic slope on a 0.01 grid there, plus 10%
/// and a floor for the grid's and the differences' errors (eso_test.cpp checks it on a finer grid).
template <typename S>
S gainCurvatureBound(S w, S d, ObserverGain gain) {
  if (gain == ObserverGain::kLinear || !(d > S(0))) return S(0);
  const S h = S(0.01);  // in S: a float build links no double libm for this
  S m = S(0);
  for (int k = 0; k <= 4000; ++k) {
    const S e = S(0.01) * S(k);
    const S c = (gainFunctionSlope(e + h, w, d, gain) - gainFunctionSlope(e - h, w, d, gain)) / (S(2) * h);
    m = std::fmax(m, std::fabs(c));
  }
  return S(1.1) * m + S(1e-6);
}

/// Three independent scalar ESOs (one per axis) sharing w, d and the gain mode.
template <typename S>
class VariableGainEso {
 public:
  VariableGainEso() = default;
  explicit VariableGainEso(const EsoParams<S>& p) { setParams(p); }

  void setParams(const EsoParams<S>& p) {
    p_ = p;
    slope0_ = gainFunctionSlope(S(0), p.w, p.d, p.gain);
    curvature_max_ = gainCurvatureBound(p.w, p.d, p.gain);
    den_max_ = p.w + S(0.5) * p.d;
    for (int i = 0; i < 3; ++i) gain_(i) = p.alpha(i) / p.eps(i);
    kappa_dt_[0] = kappa_dt_[1] = S(-1);
    g_.setZero();
    slope_.setConstant(slope0_);
    forgetDecays();
  }
  const EsoParams<S>& params() const { return p_; }

  /// Start from the first measurement: h = x, Δ̂ = 0.
  void reset(const Vec3<S>& x) {
    h_ = x;
    e_.setZero();
    delta_hat_.setZero();
    g_.setZero();
    slope_.setConstant(slope0_);
    forgetDecays();
  }

  /// Continue from a measurement x after a gap (frozen observer): h = x − e with the error e
  /// and the estimate Δ̂ kept. Returns false (and changes nothing) on non-finite x.
  bool rebase(const Vec3<S>& x) {
    if (!x.allFinite()) return false;
    h_ = x - e_;
    return true;
  }

  /// One step: x_k is the new measurement, u the input applied over the last dt seconds.
  /// Returns false (and changes nothing) on non-finite input or dt <= 0.
  bool update(const Vec3<S>& x, const Vec3<S>& u, S dt) {
    // v − v is 0 for a finite v and NaN otherwise: one sum checks all six inputs.
    if (!(dt > S(0)) || !std::isfinite(dt) || !((x - x).sum() + (u - u).sum() == S(0))) return false;
    // κ = dt·α/ε for the last two distinct dt (the position loop's interval alternates).
    int k = dt == kappa_dt_[0] ? 0 : dt == kappa_dt_[1] ? 1 : -1;
    if (k < 0) {
      k = kappa_next_;
      kappa_next_ = 1 - kappa_next_;
      kappa_dt_[k] = dt;
      for (int i = 0; i < 3; ++i) kappa_[k](i) = dt * p_.alpha(i) / p_.eps(i);
    }
    const Vec3<S>& kappa = kappa_[k];
    for (int i = 0; i < 3; ++i) {
      const S e_minus = x(i) - (h_(i) + dt * u(i));
      const S g = solveImplicit(i, e_minus, kappa(i));
      // α g(e)/ε (= (e⁻ − e)/dt at the root), evaluated directly: no cancellation in float.
      delta_hat_(i) = gain_(i) * g;
      h_(i) = x(i) - e_(i);
    }
    return true;
  }

  const Vec3<S>& estimate() const { return delta_hat_; }  ///< Δ̂, units of x per second
  const Vec3<S>& auxState() const { return h_; }          ///< h
  const Vec3<S>& error() const { return e_; }             ///< e = x − h

  /// Small-error bandwidth α g'(0)/ε per axis, rad/s.
  Vec3<S> smallErrorBandwidth() const {
    Vec3<S> b;
    for (int i = 0; i < 3; ++i)
      b(i) = p_.alpha(i) / p_.eps(i) * gainFunctionSlope(S(0), p_.w, p_.d, p_.gain);
    return b;
  }

 private:
  // Root e of F(e) = e + κ g(e) − r (unique, between 0 and r), into e_(i); returns g(e).
  // Bracketed Newton, one evaluation of g and g' per iteration (gainAndSlopeFromDecay, with
  // e^{−|e|} from decay(): a product with the last value, std::exp every kExactEvery-th time; its
  // error, within about 3·kExactEvery ulp, moves g, and so the root, by as much relative: the
  // tolerance of the result is that, not the 4 ulp below). Two savings, neither of which moves
  // the root beyond the tolerance tol = 4 ulp of the iteration itself:
  //  * the start is a Newton step from the previous root, whose g and g' are kept (no exp), so
  //    a slowly varying error needs one evaluation;
  //  * the iteration stops after the step that leaves the root within tol: by Taylor's theorem a
  //    Newton step from e leaves |next − e*| <= ½κ·max|g''|·(e − e*)² (F' >= 1), and g(next) is
  //    g(e) + g'(e)(next − e) to ½max|g''|(next − e)². Once max|g''|·(1.01δ)²·max(κ, w + d/2)
  //    <= tol·|next| (δ the step; |e − e*| <= 1.01|δ| there) the root is within ½tol·|next| and,
  //    as |g(next)| >= |next|/(w + d/2), g(next) within ½tol·|g(next)|.
  S solveImplicit(int i, S r, S kappa) {
    if (p_.gain == ObserverGain::kLinear) {
      e_(i) = r / (S(1) + kappa / p_.w);
      return e_(i) / p_.w;
    }
    constexpr S tol = S(4) * std::numeric_limits<S>::epsilon();
    S lo = r < S(0) ? r : S(0);
    S hi = r < S(0) ? S(0) : r;
    const S prev = e_(i);
    S e = prev - (prev + kappa * g_(i) - r) / (S(1) + kappa * slope_(i));
    if (!(e > lo && e < hi)) e = r / (S(1) + kappa * slope0_);  // linearisation about 0
    const S quad = curvature_max_ * (kappa > den_max_ ? kappa : den_max_);
    for (int it = 0; it < 50; ++it) {
      const GainAndSlope<S> gs = gainAndSlopeFromDecay(e, decay(i, std::fabs(e)), p_.w, p_.d);
      const S f = e + kappa * gs.g - r;
      if (f == S(0)) return store(i, e, gs.g, gs.slope);
      if (f > S(0)) hi = e; else lo = e;
      const S fp = S(1) + kappa * gs.slope;
      const S step = f / fp;
      S next = e - step;
      const bool newton = next >= lo && next <= hi;
      if (!newton) next = S(0.5) * (lo + hi);  // Newton left the bracket
      const S dn = next - e;
      const S an = std::fabs(next);
      if ((newton && quad * S(1.0201) * step * step <= tol * an) || std::fabs(dn) <= tol * an ||
          hi - lo <= tol * std::fabs(hi)) {
        return store(i, next, gs.g + gs.slope * dn, gs.slope);
      }
      e = next;
    }
    const GainAndSlope<S> gs = gainAndSlope(e, p_.w, p_.d);
    return store(i, e, gs.g, gs.slope);
  }

  // e^{−|e|} from the last one evaluated for this axis, a_last·e^{−δ}, δ = |e| − |e|_last, with
  // e^{−δ} = 1 − δ + δ²/2 − δ³/6 + δ⁴/24 for |δ| < 2⁻¹⁰ (the usual change of the error between
  // two ticks; the first omitted term δ⁵/120 < 8e-18 is below the rounding), and std::exp
  // otherwise and at every kExactEvery-th evaluation: each product adds a few roundings, so the
  // value stays within about 3·kExactEvery ulp of e^{−|e|} (1e-14 in double, 3e-6 in float,
  // relative), and g (whose d-term it scales) as well.
  static constexpr int kExactEvery = 16;
  S decay(int i, S ae) {
    const S delta = ae - ae_last_(i);
    S a;
    if (since_exact_[i] < kExactEvery && std::fabs(delta) < S(9.765625e-4)) {
      a = a_last_(i) * (S(1) - delta * (S(1) - delta * (S(0.5) - delta * (S(1) / S(6) - delta * (S(1) / S(24))))));
      ++since_exact_[i];
    } else {
      a = std::exp(-ae);
      since_exact_[i] = 0;
    }
    ae_last_(i) = ae;
    a_last_(i) = a;
    return a;
  }
  void forgetDecays() { since_exact_[0] = since_exact_[1] = since_exact_[2] = kExactEvery; }

  S store(int i, S e, S g, S slope) {
    e_(i) = e;
    g_(i) = g;
    slope_(i) = slope;
    return g;
  }

  EsoParams<S> p_{};
  Vec3<S> h_ = Vec3<S>::Zero();
  Vec3<S> e_ = Vec3<S>::Zero();
  Vec3<S> delta_hat_ = Vec3<S>::Zero();
  Vec3<S> g_ = Vec3<S>::Zero();      // g(e) at the last root, per axis
  Vec3<S> slope_ = Vec3<S>::Ones();  // g'(e) there (a start for the next solve)
  S slope0_ = S(1);                  // g'(0)
  S curvature_max_ = S(0);           // an upper bound of |g''| over all e
  S den_max_ = S(3);                 // w + d/2, the largest denominator of g
  Vec3<S> gain_ = Vec3<S>::Constant(S(2));  // α/ε
  Vec3<S> kappa_[2] = {Vec3<S>::Zero(), Vec3<S>::Zero()};  // κ = dt·α/ε for dt = kappa_dt_[k]
  S kappa_dt_[2] = {S(-1), S(-1)};
  int kappa_next_ = 0;
  Vec3<S> ae_last_ = Vec3<S>::Zero(), a_last_ = Vec3<S>::Ones();  // |e| and e^{−|e|} last evaluated
  int since_exact_[3] = {kExactEvery, kExactEvery, kExactEvery};   // evaluations since std::exp
};

}  // namespace pregme
