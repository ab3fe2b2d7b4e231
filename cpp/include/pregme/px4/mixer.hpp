// pregme/px4/mixer.hpp — PX4 v1.13 MultirotorMixer for quad X with MC_AIRMODE = 0
// (reference/px4-v1.13-cascade.md §4 "Mixer, quad X"): sequential desaturation, thrust reduced
// only, roll/pitch before yaw, and the saturation flags the rate controller's integrator reads.
//
// Inputs: normalised roll, pitch, yaw torque in [-1, 1] and collective thrust in [0, 1].
// Outputs: motor values o_i in [0, 1] in PX4 order (1 front-right CCW, 2 rear-left CCW,
// 3 front-left CW, 4 rear-right CW). THR_MDL_FAC = 0 (thrust ∝ o) and no slew-rate limit, the
// v1.13 defaults. Templated on the scalar, no heap, no exceptions.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "pregme/types.hpp"

namespace pregme::px4 {

/// Per-rotor scales of PX4's normalised quad-X mix (geometry "4x", Ct = 1, Cm = 0.05).
template <typename S>
struct QuadXScales {
  static constexpr S kRp = S(0.707107);
  Vec4<S> roll{-kRp, kRp, kRp, -kRp};
  Vec4<S> pitch{kRp, -kRp, kRp, -kRp};
  Vec4<S> yaw{S(1), S(1), S(-1), S(-1)};
  Vec4<S> thrust{S(1), S(1), S(1), S(1)};
};

/// Which control axes could not be achieved in which direction (PX4's saturation_status).
struct MixerSaturation {
  bool roll_pos{false}, roll_neg{false};
  bool pitch_pos{false}, pitch_neg{false};
  bool yaw_pos{false}, yaw_neg{false};
  bool thrust_pos{false}, thrust_neg{false};
  bool motor_pos{false}, motor_neg{false};  ///< set by a desaturation step
};

template <typename S>
class QuadXMixer {
 public:
  /// Upper output bound allowed while desaturating with yaw (PX4: some yaw at full thrust).
  static constexpr S kYawHeadroom = S(1.15);

  /// Motor values for (roll, pitch, yaw, thrust). Non-finite inputs count as 0.
  Vec4<S> mix(S roll, S pitch, S yaw, S thrust) {
    sat_ = {};
    roll = clean(roll, S(-1), S(1));
    pitch = clean(pitch, S(-1), S(1));
    yaw = clean(yaw, S(-1), S(1));
    thrust = clean(thrust, S(0), S(1));

    // 1: roll, pitch, thrust.
    Vec4<S> o = roll * sc_.roll + pitch * sc_.pitch + thrust * sc_.thrust;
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
    for (int i = 0; i < kNumRotors; ++i) {
      o(i) = std::clamp(o(i), S(0), S(1));
      if (S(2) * o(i) - S(1) < S(-0.99)) flagLowClip(i);
    }
    return o;
  }

  const MixerSaturation& saturation() const { return sat_; }
  /// Motor values after desaturation, before the final clamp (for tests).
  const Vec4<S>& preClamp() const { return pre_clamp_; }
  const QuadXScales<S>& scales() const { return sc_; }

  /// One desaturation step: the gain k such that o + k·d brings the out-of-range motors back,
  /// balanced (k_min + k_max) when both ends are out. Sets the motor flags.
  S desaturationGain(const Vec4<S>& d, const Vec4<S>& o, S lo, S hi) {
    S k_min = S(0), k_max = S(0);
    for (int i = 0; i < kNumRotors; ++i) {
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
  void minimizeSaturation(const Vec4<S>& d, Vec4<S>& o, S lo, S hi, bool reduce_only) {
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

  QuadXScales<S> sc_;
  MixerSaturation sat_;
  Vec4<S> pre_clamp_{Vec4<S>::Zero()};
};

}  // namespace pregme::px4
