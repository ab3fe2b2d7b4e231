// The trial's references in compiled code: the base's trajectory (pregme/scenarios/trajectories.py) and
// the arm's joint references (pregme/scenarios/arm_profiles.py, runner.ArmSchedule).
//
// Same trial, either runner: every formula here is the Python one term for term, evaluated in the
// same order on doubles (x**n is std::pow(x, n), as CPython computes it), so both runners give the
// same bits. The Python side flattens its objects into these structs (pregme/sim/compiled.py).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "pregme/types.hpp"

namespace pregme::sim {

using Vec3d = std::array<double, 3>;
inline constexpr int kArmJoints = 6;  // the shipped vehicles' arm (and pregme-flight's model of it)
using Vec6d = std::array<double, kArmJoints>;
/// k arm joints at run time (0 <= k <= kMaxArmJoints): only the first k entries are used.
using JointVec = std::array<double, kMaxArmJoints>;

/// TimeWarp: path parameter s(τ) with smooth ramps (trajectories.TimeWarp).
struct TimeWarp {
  double duration = 0.0, ramp_in = 0.0, ramp_out = 0.0, s_end = 0.0;

  void operator()(double tau, double& s, double& ds, double& dds) const {
    tau = std::min(std::max(tau, 0.0), duration);
    const double r_in = ramp_in, r_out = ramp_out, d = duration;
    if (r_in > 0.0 && tau < r_in) {
      const double x = tau / r_in;
      s = r_in * (std::pow(x, 3.0) - 0.5 * std::pow(x, 4.0));
      ds = x * x * (3.0 - 2.0 * x);
      dds = 6.0 * x * (1.0 - x) / r_in;
      return;
    }
    if (r_out > 0.0 && tau > d - r_out) {
      const double x = (d - tau) / r_out;
      s = s_end - r_out * (std::pow(x, 3.0) - 0.5 * std::pow(x, 4.0));
      ds = x * x * (3.0 - 2.0 * x);
      dds = -6.0 * x * (1.0 - x) / r_out;
      return;
    }
    s = tau - 0.5 * r_in;
    ds = 1.0;
    dds = 0.0;
  }
};

/// One trajectory segment (trajectories.Hold/Step/MinJerkMove/Cruise/Circle/FigureEight).
struct Segment {
  enum Kind { kHold = 0, kMove = 1, kCruise = 2, kCircle = 3, kFigureEight = 4 };
  int kind = kHold;
  Vec3d start{};     // hold/step: the point held; others: where the segment starts
  Vec3d vec{};       // move: delta; cruise: velocity; circle: centre
  double a = 0.0;    // move: duration; circle: radius; figure8: amp_x
  double b = 0.0;    // circle: omega; figure8: amp_y
  double c = 0.0;    // figure8: omega
  TimeWarp warp{};   // cruise, circle, figure8

  void evaluate(double tau, Vec3d& p, Vec3d& v, Vec3d& acc) const {
    switch (kind) {
      case kMove: {
        const double d = a;
        const double x = std::min(std::max(tau / d, 0.0), 1.0);
        const double m = std::pow(x, 3.0) * (10.0 + x * (-15.0 + 6.0 * x));
        const double dm = 30.0 * x * x * std::pow(1.0 - x, 2.0) / d;
        const double ddm = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (d * d);
        for (int i = 0; i < 3; ++i) {
          p[i] = start[i] + m * vec[i];
          v[i] = dm * vec[i];
          acc[i] = ddm * vec[i];
        }
        return;
      }
      case kCruise:
      case kCircle:
      case kFigureEight: {
        double s, ds, dds;
        warp(tau, s, ds, dds);
        Vec3d f{}, df{}, ddf{};
        path(s, f, df, ddf);
        for (int i = 0; i < 3; ++i) {
          p[i] = f[i];
          v[i] = df[i] * ds;
          acc[i] = ddf[i] * (ds * ds) + df[i] * dds;
        }
        return;
      }
      default:
        p = start;
        v = Vec3d{};
        acc = Vec3d{};
    }
  }

 private:
  void path(double s, Vec3d& f, Vec3d& df, Vec3d& ddf) const {
    if (kind == kCruise) {
      for (int i = 0; i < 3; ++i) {
        f[i] = start[i] + vec[i] * s;
        df[i] = vec[i];
        ddf[i] = 0.0;
      }
    } else if (kind == kCircle) {
      const double th = b * s;
      const double cs = std::cos(th), sn = std::sin(th);
      const double r = a, w = b;
      f = {vec[0] + r * cs, vec[1] + r * sn, vec[2] + 0.0};
      df = {-r * w * sn, r * w * cs, 0.0};
      ddf = {-r * w * w * cs, -r * w * w * sn, 0.0};
    } else {  // figure-eight
      const double ax = a, ay = b, w = c;
      const double sx = std::sin(2.0 * w * s), cx = std::cos(2.0 * w * s);
      const double sy = std::sin(w * s), cy = std::cos(w * s);
      f = {start[0] + ax * sx, start[1] + ay * sy, start[2] + 0.0};
      df = {2.0 * w * ax * cx, w * ay * cy, 0.0};
      ddf = {-4.0 * w * w * ax * sx, -w * w * ay * sy, 0.0};
    }
  }
};

/// Segments end to end from t = 0; after the last, its end point with zero rates (trajectories.Trajectory).
struct Trajectory {
  std::vector<Segment> segments;
  std::vector<double> starts;  // segment start times, s (size = segments + 1; the last is the duration)
  Vec3d final_p{};

  void operator()(double t, Vec3d& p, Vec3d& v, Vec3d& a) const {
    const int n = static_cast<int>(segments.size());
    // bisect_right(starts, t) - 1, clamped to the segments
    int i = static_cast<int>(std::upper_bound(starts.begin(), starts.end(), t) - starts.begin()) - 1;
    i = std::min(std::max(i, 0), n - 1);
    if (t > starts.back()) {
      p = final_p;
      v = Vec3d{};
      a = Vec3d{};
      return;
    }
    segments[i].evaluate(t - starts[i], p, v, a);
  }
};

/// One sinusoid on one joint (arm_profiles.Sinusoid).
struct Sinusoid {
  int joint = 0;
  double amplitude = 0.0, omega = 0.0, phase = 0.0;
};

/// A joint-trajectory profile (arm_profiles.ArmProfile.reference).
struct ArmProfile {
  JointVec q_offset{};
  std::vector<Sinusoid> terms;
  double ramp_s = 1.0;
  int n_joints = 0;

  void reference(double t, JointVec& q, JointVec& qd) const {
    t = std::max(t, 0.0);
    JointVec y = q_offset, yd{};
    for (const auto& s : terms) {
      y[s.joint] += s.amplitude * std::sin(s.omega * t + s.phase);
      yd[s.joint] += s.amplitude * s.omega * std::cos(s.omega * t + s.phase);
    }
    const double u = std::min(t / ramp_s, 1.0);
    const double ramp = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    const double ramp_d = u < 1.0 ? 30.0 * u * u * std::pow(1.0 - u, 2.0) / ramp_s : 0.0;
    for (int j = 0; j < n_joints; ++j) {
      q[j] = ramp * y[j];
      qd[j] = ramp_d * y[j] + ramp * yd[j];
    }
  }
};

/// The scenario's profiles one after the other with a quintic cross-fade (runner.ArmSchedule).
struct ArmSchedule {
  static constexpr double kBlendS = 1.0;  // runner.ARM_BLEND_S
  std::vector<double> starts;
  std::vector<ArmProfile> profiles;
  double shift = 0.0;

  void reference(double t, JointVec& q, JointVec& qd) const {
    int i = static_cast<int>(std::upper_bound(starts.begin(), starts.end(), t) - starts.begin()) - 1;
    i = std::max(i, 0);
    profile(i, t, q, qd);
    const double u = (t - starts[i]) / kBlendS;
    if (i == 0 || u >= 1.0) return;
    JointVec q0{}, qd0{};
    profile(i - 1, t, q0, qd0);
    const double b = std::pow(u, 3.0) * (10.0 - 15.0 * u + 6.0 * u * u);
    const double db = 30.0 * u * u * std::pow(1.0 - u, 2.0) / kBlendS;
    for (int j = 0; j < profiles[i].n_joints; ++j) {
      const double qn = q[j], qdn = qd[j];
      q[j] = q0[j] + b * (qn - q0[j]);
      qd[j] = qd0[j] + b * (qdn - qd0[j]) + db * (qn - q0[j]);
    }
  }

 private:
  void profile(int i, double t, JointVec& q, JointVec& qd) const {
    profiles[i].reference(std::max(t - starts[i] + shift, 0.0), q, qd);
  }
};

}  // namespace pregme::sim
