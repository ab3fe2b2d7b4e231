// pregme/px4/mixer.hpp — PX4 v1.13 MultirotorMixer with MC_AIRMODE = 0 for N rotors
// (reference/px4-v1.13-cascade.md §4 "Mixer, quad X"): sequential desaturation, thrust reduced
// only, roll/pitch before yaw, and the saturation flags the rate controller's integrator reads.
//
// Inputs: normalised roll, pitch, yaw torque in [-1, 1] and collective thrust in [0, 1].
// Outputs: motor values o_i in [0, 1] in rotor order. THR_MDL_FAC = 0 (thrust ∝ o) and no
// slew-rate limit, the v1.13 defaults. Templated on the scalar and N, no heap, no exceptions.
//
// The per-rotor scales (multirotorScales): a quad X in PX4 order (1 front-right CCW, 2 rear-left
// CCW, 3 front-left CW, 4 rear-right CW; recognised by the signs of its scales) gets PX4's
// quad_x table exactly, as the default v1.13 legacy mixer flies it. Every other layout (hexa,
// octo, quad +, ...) gets what v1.13's control allocator computes from CA_ROTORi_PX/PY/KM
// (§4 "SYS_CTRL_ALLOC=1"): the effectiveness A (rows roll = −y_i, pitch = x_i, yaw = spin_i·Cm,
// thrust = Ct; Ct = 1, Cm = 0.05; upright rotors), its pseudo-inverse M = Aᵀ(AAᵀ)⁻¹, normalised
// as ControlAllocationPseudoInverse does: roll and pitch columns both divided by
// max(‖M_roll‖, ‖M_pitch‖)/√(N/2), yaw by its largest entry, thrust by its mean. A layout with
// rank A < 4 (no independent roll, pitch, yaw and thrust) is refused (ok() false).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "pregme/allocation.hpp"  // defaultRotorSpin
#include "pregme/types.hpp"

namespace pregme::px4 {

/// Per-rotor scales of a normalised mix; the default (N = 4) is PX4's quad-X table (geometry
/// "4x", Ct = 1, Cm = 0.05). Other N default to zeros: set them with multirotorScales().
template <typename S, int N = kNumRotors>
struct MixerScales {
  static constexpr S kRp = S(0.707107);
  VecN<S, N> roll{quadX(0)}, pitch{quadX(1)}, yaw{quadX(2)}, thrust{quadX(3)};

 private:
  static VecN<S, N> quadX(int axis) {
    VecN<S, N> v = VecN<S, N>::Zero();
    if constexpr (N == 4) {
      const S t[4][4] = {{-kRp, kRp, kRp, -kRp}, {kRp, -kRp, kRp, -kRp}, {S(1), S(1), S(-1), S(-1)},
                         {S(1), S(1), S(1), S(1)}};
      v << t[axis][0], t[axis][1], t[axis][2], t[axis][3];
    }
    return v;
  }
};

template <typename S>
using QuadXScales = MixerScales<S, 4>;

/// Rotor positions of the default layout (FRD, rows): for N = 4 a unit quad X in PX4 order (its
/// scales are PX4's quad_x table); zeros otherwise (rank 0: the layout must be given).
template <typename S, int N>
Eigen::Matrix<S, N, 3> defaultRotorPos() {
  Eigen::Matrix<S, N, 3> r = Eigen::Matrix<S, N, 3>::Zero();
  if constexpr (N == 4) r << S(1), S(1), S(0), S(-1), S(-1), S(0), S(1), S(-1), S(0), S(-1), S(1), S(0);
  return r;
}

/// The mixer's scales for rotors at pos_B (FRD, m, rows, from the centre of mass) spinning
/// spin_i (+1 CCW seen from above): see the header. Returns false (scales untouched) when rank
/// A < 4 or an input is not finite.
template <typename S, int N>
bool multirotorScales(const Eigen::Matrix<S, N, 3>& pos_B, const VecN<S, N>& spin, MixerScales<S, N>& out) {
  if (!(pos_B.allFinite() && spin.allFinite())) return false;
  Eigen::Matrix<S, 4, N> A;
  for (int i = 0; i < N; ++i) {
    A(0, i) = -pos_B(i, 1);
    A(1, i) = pos_B(i, 0);
    A(2, i) = spin(i) * S(0.05);
    A(3, i) = S(1);
  }
  const Mat4<S> AAt = A * A.transpose();
  Mat4<S> AAt_inv;
  S det = S(0);
  bool invertible = false;
  // Scale-free rank test: det(AAᵀ) against the product of its diagonal (Hadamard's bound).
  const S bound = AAt(0, 0) * AAt(1, 1) * AAt(2, 2) * AAt(3, 3);
  AAt.computeInverseAndDetWithCheck(AAt_inv, det, invertible, S(0));
  if (!(invertible && bound > S(0) && det > S(1e-9) * bound)) return false;
  const Eigen::Matrix<S, N, 4> M = A.transpose() * AAt_inv;
  MixerScales<S, N> sc;
  const S rp = std::max(M.col(0).norm(), M.col(1).norm()) / std::sqrt(S(N) / S(2));
  const S y = M.col(2).maxCoeff();
  const S t = M.col(3).sum() / S(N);
  if (!(rp > S(0) && y > S(0) && t > S(0))) return false;
  sc.roll = M.col(0) / rp;
  sc.pitch = M.col(1) / rp;
  sc.yaw = M.col(2) / y;
  sc.thrust = M.col(3) / t;
  if constexpr (N == 4) {  // a quad X in PX4 order: PX4's own table, bit for bit
    const MixerScales<S, 4> x;
    bool same_signs = true;
    for (int i = 0; i < 4; ++i)
      same_signs = same_signs && sc.roll(i) * x.roll(i) > S(0) && sc.pitch(i) * x.pitch(i) > S(0) &&
                   sc.yaw(i) * x.yaw(i) > S(0);
    if (same_signs) sc = x;
  }
  out = sc;
  return true;
}

/// Which control axes could not be achieved in which direction (PX4's saturation_status).
struct MixerSaturation {
  bool roll_pos{false}, roll_neg{false};
  bool pitch_pos{false}, pitch_neg{false};
  bool yaw_pos{false}, yaw_neg{false};
  bool thrust_pos{false}, thrust_neg{false};
  bool motor_pos{false}, motor_neg{false};  ///< set by a desaturation step
};

template <typename S, int N = kNumRotors>
class MultirotorMixer {
 public:
  using VecN = Eigen::Matrix<S, N, 1>;
  /// Upper output bound allowed while desaturating with yaw (PX4: some yaw at full thrust).
  static constexpr S kYawHeadroom = S(1.15);

  MultirotorMixer() = default;
  explicit MultirotorMixer(const MixerScales<S, N>& sc) : sc_(sc) {}

  /// Motor values for (roll, pitch, yaw, thrust). Non-finite inputs count as 0.
  VecN mix(S roll, S pitch, S yaw, S thrust) {
    sat_ = {};
    roll = clean(roll, S(-1), S(1));
    pitch = clean(pitch, S(-1), S(1));
    yaw = clean(yaw, S(-1), S(1));
    thrust = clean(thrust, S(0), S(1));

    // 1: roll, pitch, thrust.
    VecN o = roll * sc_.roll + pitch * sc_.pitch + thrust * sc_.thrust;
    // 2: thrust may only be reduced (airmode off).
    minimizeSaturation(sc_.thrust, o, S(0), S(1), true);
    // 3: then give up roll, then pitch.
    minimizeSaturation(sc_.roll, o, S(0), S(1), false);
    minimizeSaturation(sc_.pitch, o, S(0), S(1), false);
    // 4: yaw on top, desaturated with yaw itself, allowing up to 1.15.
    o += yaw * sc_.yaw;
    minimizeSaturation(sc_.yaw, o, S(0), kYawHeadroom, false);
    // 5: reduce thrust so that no motor exceeds 1.
    minimizeSaturation(sc_.thrust, o, S(0), S(1), true);
    pre_clamp_ = o;

    // Output stage: clamp(2o - 1, -1, 1), i.e. o in [0, 1]; low clipping (out < -0.99) sets the
    // flags the rate integrators read. High clipping is flagged only by the slew limiter (off).
    for (int i = 0; i < N; ++i) {
      o(i) = std::clamp(o(i), S(0), S(1));
      if (S(2) * o(i) - S(1) < S(-0.99)) flagLowClip(i);
    }
    return o;
  }

  const MixerSaturation& saturation() const { return sat_; }
  /// Motor values after desaturation, before the final clamp (for tests).
  const VecN& preClamp() const { return pre_clamp_; }
  const MixerScales<S, N>& scales() const { return sc_; }

  /// One desaturation step: the gain k such that o + k·d brings the out-of-range motors back,
  /// balanced (k_min + k_max) when both ends are out. Sets the motor flags.
  S desaturationGain(const VecN& d, const VecN& o, S lo, S hi) {
    S k_min = S(0), k_max = S(0);
    for (int i = 0; i < N; ++i) {
      if (std::abs(d(i)) < S(std::numeric_limits<float>::epsilon())) continue;  // PX4: FLT_EPSILON
      if (o(i) < lo) {
        const S k = (lo - o(i)) / d(i);
        k_min = std::min(k_min, k);
        k_max = std::max(k_max, k);
        sat_.motor_neg = true;
      }
      if (o(i) > hi) {
        const S k = (hi - o(i)) / d(i);
        k_min = std::min(k_min, k);
        k_max = std::max(k_max, k);
        sat_.motor_pos = true;
      }
    }
    return k_min + k_max;
  }

  /// Apply the gain, then half of the recomputed gain (equalises two-sided saturation).
  /// reduce_only: do nothing if the first gain would increase along d.
  void minimizeSaturation(const VecN& d, VecN& o, S lo, S hi, bool reduce_only) {
    const S k1 = desaturationGain(d, o, lo, hi);
    if (reduce_only && k1 > S(0)) return;
    o += k1 * d;
    const S k2 = S(0.5) * desaturationGain(d, o, lo, hi);
    o += k2 * d;
  }

 private:
  static S clean(S v, S lo, S hi) { return std::isfinite(v) ? std::clamp(v, lo, hi) : S(0); }

  /// Motor i at its lower limit: any axis whose command would lower it further is saturated.
  void flagLowClip(int i) {
    if (sc_.roll(i) > S(0)) sat_.roll_neg = true; else if (sc_.roll(i) < S(0)) sat_.roll_pos = true;
    if (sc_.pitch(i) > S(0)) sat_.pitch_neg = true; else if (sc_.pitch(i) < S(0)) sat_.pitch_pos = true;
    if (sc_.yaw(i) > S(0)) sat_.yaw_neg = true; else if (sc_.yaw(i) < S(0)) sat_.yaw_pos = true;
    sat_.thrust_neg = true;
  }

  MixerScales<S, N> sc_;
  MixerSaturation sat_;
  VecN pre_clamp_{VecN::Zero()};
};

template <typename S>
using QuadXMixer = MultirotorMixer<S, 4>;

}  // namespace pregme::px4
