// The quad-X allocator exactly as it was before the N-rotor generalisation (commit 4534710),
// frozen in its own namespace so that allocation_test.cpp can show the N = 4 instance of
// pregme/allocation.hpp gives the same bits. Test-only; never included by the library.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "pregme/types.hpp"

namespace pregme::frozen {

/// Vehicle geometry and limits for the allocation. Valid: an invertible B, 0 <= f_min < f_max.
template <typename S>
struct RotorGeometry {
  Mat43<S> pos_B = Mat43<S>::Zero();   ///< rotor positions, FRD, m, PX4 order (rows)
  Vec4<S> spin = Vec4<S>(S(1), S(1), S(-1), S(-1));  ///< +1 CCW, −1 CW
  S yaw_moment_coeff = S(0.016);       ///< k_m, drag torque per unit thrust, m
  S thrust_min = S(0);                 ///< per-rotor minimum, N
  S thrust_max = S(20);                ///< per-rotor maximum, N
};

/// Output of Allocator::allocate().
template <typename S>
struct AllocationResult {
  Vec4<S> rotor_thrust = Vec4<S>::Zero();  ///< N, PX4 order, inside the limits
  S thrust = S(0);                         ///< achieved T, N
  Vec3<S> torque = Vec3<S>::Zero();        ///< achieved τ, FRD, N·m
  bool thrust_saturated = false;           ///< T differs from the request
  bool torque_saturated = false;           ///< τ differs from the request (yaw first)
};

template <typename S>
class Allocator {
 public:
  /// Build B and B⁻¹. Returns false if the geometry is invalid (B singular, bad limits).
  bool configure(const RotorGeometry<S>& g) {
    g_ = g;
    for (int i = 0; i < kNumRotors; ++i) {
      B_(0, i) = S(1);
      B_(1, i) = -g.pos_B(i, 1);
      B_(2, i) = g.pos_B(i, 0);
      B_(3, i) = g.spin(i) * g.yaw_moment_coeff;
    }
    bool invertible = false;
    S det = S(0);
    B_.computeInverseAndDetWithCheck(B_inv_, det, invertible, S(1e-9));
    ok_ = invertible && g.pos_B.allFinite() && std::isfinite(g.thrust_min) &&
          std::isfinite(g.thrust_max) && g.thrust_min >= S(0) && g.thrust_max > g.thrust_min;
    return ok_;
  }

  bool ok() const { return ok_; }
  const Mat4<S>& effectiveness() const { return B_; }
  const Mat4<S>& effectivenessInverse() const { return B_inv_; }

  /// Allocate (T, τ). The request must be finite (the controller guarantees it).
  AllocationResult<S> allocate(S thrust, const Vec3<S>& torque) const {
    AllocationResult<S> out;
    const S fmin = g_.thrust_min, fmax = g_.thrust_max, span = fmax - fmin;
    const Vec4<S> ones = B_inv_.col(0);  // rotor shares of a unit collective thrust
    Vec4<S> f_rp = B_inv_.col(1) * torque(0) + B_inv_.col(2) * torque(1);
    Vec4<S> f_y = B_inv_.col(3) * torque(2);

    // (1) Fit the torque share in the span: yaw first, then roll/pitch.
    if (spread(f_rp + f_y) > span) {
      if (spread(f_rp) > span) {
        f_y.setZero();
        const S k = span / spread(f_rp);
        f_rp *= k;
      } else {
        const S s = largestFeasibleScale(f_rp, f_y, span);
        f_y *= s;
      }
      out.torque_saturated = true;
    }
    const Vec4<S> f_tau = f_rp + f_y;

    // (2) Collective thrust: the feasible value closest to the request. With the shares
    // ones_i > 0 (a quad-X has 1/4 each), f_i = f_tau_i + T·ones_i ∈ [fmin, fmax] bounds T.
    S t_lo = -std::numeric_limits<S>::infinity(), t_hi = std::numeric_limits<S>::infinity();
    for (int i = 0; i < kNumRotors; ++i) {  // comparisons, not fmax/fmin calls: no NaN here
      const S lo_i = (fmin - f_tau(i)) / ones(i), hi_i = (fmax - f_tau(i)) / ones(i);
      if (lo_i > t_lo) t_lo = lo_i;
      if (hi_i < t_hi) t_hi = hi_i;
    }
    S T = thrust;
    if (T < t_lo) T = t_lo;
    if (T > t_hi) T = t_hi;
    out.rotor_thrust = f_tau + T * ones;
    for (int i = 0; i < kNumRotors; ++i) {  // rounding only
      S& f = out.rotor_thrust(i);
      if (f < fmin) f = fmin;
      if (f > fmax) f = fmax;
    }
    const Vec4<S> achieved = B_ * out.rotor_thrust;
    out.thrust = achieved(0);
    out.torque = achieved.template tail<3>();
    const S tol = S(1e3) * std::numeric_limits<S>::epsilon() * (S(1) + std::fabs(thrust));
    out.thrust_saturated = std::fabs(out.thrust - thrust) > tol;
    return out;
  }

 private:
  static S spread(const Vec4<S>& f) { return f.maxCoeff() - f.minCoeff(); }

  // Largest s in [0, 1] with spread(a + s·b) <= span, given spread(a) <= span: every pair
  // (i, j) gives the linear constraint (a_i − a_j) + s (b_i − b_j) <= span.
  static S largestFeasibleScale(const Vec4<S>& a, const Vec4<S>& b, S span) {
    S s = S(1);
    for (int i = 0; i < kNumRotors; ++i)
      for (int j = 0; j < kNumRotors; ++j) {
        const S db = b(i) - b(j);
        if (db > S(0)) s = std::fmin(s, (span - (a(i) - a(j))) / db);
      }
    return s > S(0) ? s : S(0);
  }

  RotorGeometry<S> g_{};
  Mat4<S> B_ = Mat4<S>::Zero();
  Mat4<S> B_inv_ = Mat4<S>::Zero();
  bool ok_ = false;
};

}  // namespace pregme::frozen
