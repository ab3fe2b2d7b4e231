// pregme/flight/thrust.hpp — PX4's hover-thrust mapping as the flight code uses it
// (reference/pregme-public-flight-code.md §1 "Thrust (PX4 scheme)"). NED, normalised thrust.
//
// From the commanded acceleration a (m/s², NED, gravity NOT included: a = 0 is hover):
//   1. b_z = normalize(−a_x, −a_y, G)  (G = 9.8066, the code constant);
//   2. limitTilt(b_z, e3, tilt_max)  (px4/position_control.hpp);
//   3. T_c = (a_z h / 9.80665 − h) / max(b_z·e3, 0.1)  (NaN → 0),  T_c = min(T_c, −T_min);
//   4. thr = b_z T_c,  thr_z >= −T_max,  |thr_xy| <= sqrt(T_max² − thr_z²)  (vertical priority).
// h is the hover thrust, clamped to [0.1, 0.9] and then to [T_min, T_max]. The result thr is the
// normalised thrust vector (NED, pointing up in hover: thr = (0, 0, −h)); its norm is the collective
// thrust in [0, 1] and −thr its body-z axis.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/px4/position_control.hpp"
#include "pregme/types.hpp"

namespace pregme::flight {

template <typename S>
struct ThrustParams {
  S hover = S(0.5);                       ///< h, normalised hover thrust, (0, 1)
  S thr_min = S(0.12);                    ///< T_min, normalised, [0, 1)
  S thr_max = S(1.0);                     ///< T_max, normalised, (T_min, 1]
  S tilt_max = S(45.0 * M_PI / 180.0);    ///< rad, (0, π/2)
};

/// Step 4's vertical priority: |thr_xy| <= sqrt(T_max² − thr_z²), xy scaled down (direction kept).
template <typename S>
void limitHorizontalThrust(Vec3<S>& thr, S thr_max) {
  const S xy_max = std::sqrt(std::max(thr_max * thr_max - thr(2) * thr(2), S(0)));
  const S xy = std::hypot(thr(0), thr(1));
  if (xy > xy_max && xy > S(0)) {
    thr(0) *= xy_max / xy;
    thr(1) *= xy_max / xy;
  }
}

/// The normalised thrust vector thr (NED) for the commanded acceleration a (NED, m/s²).
template <typename S>
Vec3<S> hoverThrustMapping(const Vec3<S>& a, const ThrustParams<S>& p) {
  const S kCodeG = S(9.8066), kOneG = S(9.80665);
  const S t_min = std::max(p.thr_min, S(1e-3));
  const S h = std::clamp(std::clamp(p.hover, S(0.1), S(0.9)), t_min, p.thr_max);
  Vec3<S> bz(-a(0), -a(1), kCodeG);
  if (!bz.allFinite()) bz = Vec3<S>(S(0), S(0), S(1));
  bz.normalize();
  px4::limitTilt<S>(bz, Vec3<S>(S(0), S(0), S(1)), p.tilt_max);
  S tc = (a(2) * h / kOneG - h) / std::max(bz(2), S(0.1));
  if (!std::isfinite(tc)) tc = S(0);
  tc = std::min(tc, -t_min);
  Vec3<S> thr = bz * tc;
  thr(2) = std::max(thr(2), -p.thr_max);
  limitHorizontalThrust(thr, p.thr_max);
  return thr;
}

}  // namespace pregme::flight
