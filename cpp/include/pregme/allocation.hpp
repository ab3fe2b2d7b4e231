// pregme/allocation.hpp — multirotor control allocation: (T, τ) → N rotor thrusts within limits.
//
// Conventions: types.hpp. N rotors (N >= 4, a template parameter, no heap), each vertical in the
// body; the default N = 4 is quad-X in PX4 order (1 front-right, 2 rear-left, 3 front-left,
// 4 rear-right). Rotor i at r_i (FRD, m, from the base's centre of mass) pushes −f_i e3 (up) and
// adds the drag torque spin_i·k_m·f_i about +z_B (spin = +1 for CCW seen from above). So
//   T = Σ f_i,  τ = Σ r_i × (−f_i e3) + spin_i k_m f_i e3  =  Σ (−r_y,i, r_x,i, spin_i k_m) f_i,
// i.e. [T; τ] = B f with the 4×N effectiveness matrix B. configure() computes its inverse once:
// B⁻¹ for N = 4 (as before the generalisation, so quad results are bit-identical), otherwise the
// minimum-norm right inverse B⁺ = Bᵀ(BBᵀ)⁻¹ (PX4's multirotor allocator takes the same). A layout
// whose B has rank < 4 cannot produce thrust, roll, pitch and yaw independently: configure()
// refuses it (Allocator::Status says why).
//
// Desaturation (attitude authority first), the same steps for every N: f = B⁺[T; τ] is used when
// inside [f_min, f_max]. Otherwise
//   (1) the torque's share f_τ = B⁺[0; τ] = f_rp + f_y (roll/pitch columns, yaw column) must fit
//       in the span f_max − f_min, i.e. max_i f_τ,i − min_i f_τ,i <= span. If it does not: when
//       f_rp alone fits, f_y is scaled by the largest s in [0, 1] that fits (exact: the minimum of
//       (span − (a_i − a_j)) / (b_i − b_j) over the N² rotor pairs with b_i > b_j); otherwise yaw
//       is dropped and f_rp scaled by span / spread(f_rp), keeping the roll/pitch direction.
//   (2) the collective is then moved to the feasible value closest to the request: each rotor's
//       f_τ,i + T·u_i ∈ [f_min, f_max] (u = B⁺ e_T, the rotor shares of a unit collective: 1/N on
//       a symmetric ring) bounds T from both sides; T is clamped into the intersection.
// So the order is: thrust is given up first, then yaw, then roll and pitch together. The achieved
// (T, τ) = B f is reported: it is what the ESOs must use as their input.
// For N > 4 "inside the limits" is judged on the minimum-norm solution: a wrench that only another
// point of B's null space reaches within the limits is desaturated, as in PX4 (no search of the
// null space; an exact search would be a linear program per update). The N = 4 instance takes
// B⁻¹ and is bit-identical to the quad allocator before N rotors (cpp/tests/allocation_quad_frozen.hpp).
// Every controller that allocates reports a layout this refuses: PreGMEController::configure()
// (paramsOk() false, allocator().status() kRankDeficient), Indi::setParams(), px4::Cascade::setParams()
// and flight::FlightController::configure() (their own mixers, px4/mixer.hpp, test the same rank);
// the Python adapters turn it into one line (pregme.controllers.base.rotor_count).
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "pregme/types.hpp"

namespace pregme {

/// Rotor spins of the default geometry: PX4's quad-X order for N = 4, alternating CCW/CW
/// otherwise (set them for the layout at hand).
template <typename S, int N>
Eigen::Matrix<S, N, 1> defaultRotorSpin() {
  Eigen::Matrix<S, N, 1> spin;
  if constexpr (N == 4) {
    spin << S(1), S(1), S(-1), S(-1);
  } else {
    for (int i = 0; i < N; ++i) spin(i) = (i % 2 == 0) ? S(1) : S(-1);
  }
  return spin;
}

/// Vehicle geometry and limits for the allocation. Valid: B of rank 4, 0 <= f_min < f_max.
template <typename S, int N = kNumRotors>
struct RotorGeometry {
  static_assert(N >= 4, "a multirotor needs at least 4 rotors for independent thrust, roll, pitch, yaw");
  static constexpr int kRotors = N;
  Eigen::Matrix<S, N, 3> pos_B = Eigen::Matrix<S, N, 3>::Zero();  ///< rotor positions, FRD, m (rows)
  Eigen::Matrix<S, N, 1> spin = defaultRotorSpin<S, N>();         ///< +1 CCW, −1 CW
  S yaw_moment_coeff = S(0.016);       ///< k_m, drag torque per unit thrust, m
  S thrust_min = S(0);                 ///< per-rotor minimum, N
  S thrust_max = S(20);                ///< per-rotor maximum, N
};

/// Output of Allocator::allocate().
template <typename S, int N = kNumRotors>
struct AllocationResult {
  Eigen::Matrix<S, N, 1> rotor_thrust = Eigen::Matrix<S, N, 1>::Zero();  ///< N, rotor order, inside the limits
  S thrust = S(0);                         ///< achieved T, N
  Vec3<S> torque = Vec3<S>::Zero();        ///< achieved τ, FRD, N·m
  bool thrust_saturated = false;           ///< T differs from the request
  bool torque_saturated = false;           ///< τ differs from the request (yaw first)
};

template <typename S, int N = kNumRotors>
class Allocator {
 public:
  using VecN = Eigen::Matrix<S, N, 1>;
  using Effectiveness = Eigen::Matrix<S, 4, N>;         ///< B: rotor thrusts → [T; τ]
  using EffectivenessInverse = Eigen::Matrix<S, N, 4>;  ///< B⁻¹ (N = 4) or B⁺ (N > 4)

  /// Why configure() refused a geometry (kOk: it did not).
  enum class Status { kOk, kNotConfigured, kNonFinite, kBadLimits, kRankDeficient };

  /// Build B and its inverse. Returns false if the geometry is invalid (status() says why).
  bool configure(const RotorGeometry<S, N>& g) {
    g_ = g;
    for (int i = 0; i < N; ++i) {
      B_(0, i) = S(1);
      B_(1, i) = -g.pos_B(i, 1);
      B_(2, i) = g.pos_B(i, 0);
      B_(3, i) = g.spin(i) * g.yaw_moment_coeff;
    }
    bool invertible = false;
    S det = S(0);
    if constexpr (N == 4) {
      B_.computeInverseAndDetWithCheck(B_inv_, det, invertible, S(1e-9));
    } else {
      // det(BBᵀ) = det(B)² for a square B: the same test as N = 4's, squared.
      const Mat4<S> BBt = B_ * B_.transpose();
      Mat4<S> BBt_inv;
      BBt.computeInverseAndDetWithCheck(BBt_inv, det, invertible, S(1e-18));
      B_inv_ = B_.transpose() * BBt_inv;
    }
    if (!(g.pos_B.allFinite() && g.spin.allFinite() && std::isfinite(g.yaw_moment_coeff) &&
          std::isfinite(g.thrust_min) && std::isfinite(g.thrust_max))) {
      status_ = Status::kNonFinite;
    } else if (!(g.thrust_min >= S(0) && g.thrust_max > g.thrust_min)) {
      status_ = Status::kBadLimits;
    } else if (!invertible) {
      status_ = Status::kRankDeficient;
    } else {
      status_ = Status::kOk;
    }
    ok_ = status_ == Status::kOk;
    return ok_;
  }

  bool ok() const { return ok_; }
  Status status() const { return status_; }
  static constexpr int rotors() { return N; }
  const Effectiveness& effectiveness() const { return B_; }
  const EffectivenessInverse& effectivenessInverse() const { return B_inv_; }

  /// Allocate (T, τ). The request must be finite (the controller guarantees it).
  AllocationResult<S, N> allocate(S thrust, const Vec3<S>& torque) const {
    AllocationResult<S, N> out;
    const S fmin = g_.thrust_min, fmax = g_.thrust_max, span = fmax - fmin;
    const VecN ones = B_inv_.col(0);  // rotor shares of a unit collective thrust
    VecN f_rp = B_inv_.col(1) * torque(0) + B_inv_.col(2) * torque(1);
    VecN f_y = B_inv_.col(3) * torque(2);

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
    const VecN f_tau = f_rp + f_y;

    // (2) Collective thrust: the feasible value closest to the request. Each rotor's
    // f_i = f_tau_i + T·ones_i ∈ [fmin, fmax] bounds T. The shares ones_i are positive when the
    // centre of mass lies inside the rotors' hull (quad-X: 1/4 each, a symmetric N-rotor: 1/N);
    // a negative share flips its bounds, a zero share bounds nothing.
    S t_lo = -std::numeric_limits<S>::infinity(), t_hi = std::numeric_limits<S>::infinity();
    for (int i = 0; i < N; ++i) {  // comparisons, not fmax/fmin calls: no NaN here
      S lo_i, hi_i;
      if (ones(i) > S(0)) {
        lo_i = (fmin - f_tau(i)) / ones(i);
        hi_i = (fmax - f_tau(i)) / ones(i);
      } else if (ones(i) < S(0)) {
        lo_i = (fmax - f_tau(i)) / ones(i);
        hi_i = (fmin - f_tau(i)) / ones(i);
      } else {
        continue;
      }
      if (lo_i > t_lo) t_lo = lo_i;
      if (hi_i < t_hi) t_hi = hi_i;
    }
    S T = thrust;
    if (T < t_lo) T = t_lo;
    if (T > t_hi) T = t_hi;
    out.rotor_thrust = f_tau + T * ones;
    for (int i = 0; i < N; ++i) {  // rounding only
      S& f = out.rotor_thrust(i);
      if (f < fmin) f = fmin;
      if (f > fmax) f = fmax;
    }
    const Vec4<S> achieved = B_ * out.rotor_thrust;  // 4×N · N
    out.thrust = achieved(0);
    out.torque = achieved.template tail<3>();
    const S tol = S(1e3) * std::numeric_limits<S>::epsilon() * (S(1) + std::fabs(thrust));
    out.thrust_saturated = std::fabs(out.thrust - thrust) > tol;
    return out;
  }

 private:
  static S spread(const VecN& f) { return f.maxCoeff() - f.minCoeff(); }

  // Largest s in [0, 1] with spread(a + s·b) <= span, given spread(a) <= span: every pair
  // (i, j) gives the linear constraint (a_i − a_j) + s (b_i − b_j) <= span.
  static S largestFeasibleScale(const VecN& a, const VecN& b, S span) {
    S s = S(1);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        const S db = b(i) - b(j);
        if (db > S(0)) s = std::fmin(s, (span - (a(i) - a(j))) / db);
      }
    return s > S(0) ? s : S(0);
  }

  RotorGeometry<S, N> g_{};
  Effectiveness B_ = Effectiveness::Zero();
  EffectivenessInverse B_inv_ = EffectivenessInverse::Zero();
  Status status_ = Status::kNotConfigured;
  bool ok_ = false;
};

}  // namespace pregme
