// pregme/flight/injection.hpp — the flight code's protected injection of the position
// disturbance estimate (reference/pregme-public-flight-code.md §1 "Protected injection"), per axis:
//   x = Δ̂ + Δv_c  →  clamp to ±limit_i  →  y ← a·y + (1 − a)·x,  a = exp(−2π f_c dt)  →
//   out = sign(y)·max(|y| − dead_zone, 0);  if |out| <= 1e-6 then y ← 0.95·y.
// An uncontrolled axis (no finite setpoint) or a non-finite value gives 0 and resets the filter.
// dt is clamped to [0.001, 0.04] s. Defaults: limits 1.5/1.5/2.0 m/s², f_c = 1.5 Hz, dead zone 0.03.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/types.hpp"

namespace pregme::flight {

template <typename S>
struct InjectionParams {
  Vec3<S> limit = Vec3<S>(S(1.5), S(1.5), S(2.0));  ///< clamp, m/s², > 0
  S cutoff_hz = S(1.5);                             ///< low-pass cut-off, Hz, > 0
  S dead_zone = S(0.03);                            ///< soft dead zone, m/s², >= 0
};

template <typename S>
class ProtectedInjection {
 public:
  void configure(const InjectionParams<S>& p) { p_ = p; reset(); }
  void reset() { y_.setZero(); }

  /// One cycle. controlled_i: axis i has a finite setpoint.
  Vec3<S> step(const Vec3<S>& x, const bool controlled[3], S dt) {
    dt = std::isfinite(dt) ? std::clamp(dt, S(0.001), S(0.04)) : S(0.001);
    const S a = std::exp(S(-2) * S(M_PI) * p_.cutoff_hz * dt);
    Vec3<S> out = Vec3<S>::Zero();
    for (int i = 0; i < 3; ++i) {
      if (!controlled[i] || !std::isfinite(x(i))) {
        y_(i) = S(0);
        continue;
      }
      const S xc = std::clamp(x(i), -p_.limit(i), p_.limit(i));
      y_(i) = a * y_(i) + (S(1) - a) * xc;
      const S mag = std::fabs(y_(i)) - p_.dead_zone;
      out(i) = mag > S(0) ? std::copysign(mag, y_(i)) : S(0);
      if (std::fabs(out(i)) <= S(1e-6)) y_(i) *= S(0.95);
    }
    return out;
  }

  const Vec3<S>& filterState() const { return y_; }

 private:
  InjectionParams<S> p_{};
  Vec3<S> y_ = Vec3<S>::Zero();
};

}  // namespace pregme::flight
