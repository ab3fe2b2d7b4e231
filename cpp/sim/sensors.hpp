// The trial's sensors and onboard estimator in compiled code: motion capture (pregme/sim/sensors.py
// Mocap), IMU (Imu), joint encoders (JointEncoders) and the delay-compensated velocity filter
// (pregme/sim/estimator.py). Each is the Python one term for term (same order of operations on
// doubles), so both runners give the same bits.
//
// Randomness: none is drawn here. The Python side draws every number from the trial's own
// SeedSequence streams, exactly as the Python sensors would draw them, and hands them in:
// the motion-capture schedule (capture step, dropped or not, arrival time, scaled position noise;
// none of it depends on the flight), the IMU's standard-normal rows, the encoders' rows.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstddef>
#include <deque>
#include <limits>
#include <vector>

#include "references.hpp"

namespace pregme::sim {

/// One motion-capture frame (sensors.MocapFrame).
struct MocapFrame {
  double stamp = 0.0, arrival = 0.0;
  Vec3d p{};
};

/// Motion capture with its pre-drawn schedule.
struct Mocap {
  // Schedule, one entry per capture: the physics step it is taken at, whether it is lost, its
  // arrival time (s) and its position noise (m, already scaled by the noise SD).
  std::vector<long> capture_step;
  std::vector<unsigned char> dropped;
  std::vector<double> arrival;
  std::vector<double> noise;  // 3 per capture
  std::size_t next = 0;       // index of the next capture
  double max_age_s = 0.1;
  std::deque<MocapFrame> pending;
  MocapFrame latest{};

  long nextStep(long never) const { return next < capture_step.size() ? capture_step[next] : never; }

  /// Take the frame due now from the true position (m, NED).
  void capture(double t, const Vec3d& p_true) {
    const std::size_t i = next++;
    if (dropped[i]) return;
    MocapFrame f;
    f.stamp = t;
    f.arrival = arrival[i];
    for (int a = 0; a < 3; ++a) f.p[a] = p_true[a] + noise[3 * i + a];
    pending.push_back(f);
  }

  bool valid(double t) const { return t - latest.stamp <= max_age_s; }
};

/// IMU (sensors.Imu.sample); rows of 9 standard normals per sample: gyro, accel, attitude drive.
struct Imu {
  const double* rows = nullptr;
  std::size_t n_rows = 0, next = 0;
  // Rotor vibration after the onboard filter (sensors.imu_vibration): 6 per sample (gyro, accel)
  // from this loop's first sample on; nullptr: none.
  const double* vib = nullptr;
  std::size_t n_vib = 0;
  double gyro_sd = 0.0, accel_sd = 0.0, att_phi = 0.0, att_drive = 0.0;
  Vec3d gyro_bias{}, att_err{};
  Vec3d gyro{}, accel{};
  std::array<double, 4> q{1.0, 0.0, 0.0, 0.0};
  double stamp = -std::numeric_limits<double>::infinity();

  void sample(double t, const double* q_true, const Vec3d& omega_true, const Vec3d& sf_true) {
    const double* n = rows + 9 * next++;
    if (stamp > -std::numeric_limits<double>::infinity()) {
      for (int a = 0; a < 3; ++a) att_err[a] = att_phi * att_err[a] + att_drive * n[6 + a];
    }
    if (vib) {
      const double* v = vib + 6 * (next - 1);
      for (int a = 0; a < 3; ++a) {
        gyro[a] = omega_true[a] + gyro_bias[a] + gyro_sd * n[a] + v[a];
        accel[a] = sf_true[a] + accel_sd * n[3 + a] + v[3 + a];
      }
    } else {
      for (int a = 0; a < 3; ++a) {
        gyro[a] = omega_true[a] + gyro_bias[a] + gyro_sd * n[a];
        accel[a] = sf_true[a] + accel_sd * n[3 + a];
      }
    }
    const double x0 = att_err[0], y0 = att_err[1], z0 = att_err[2];
    const double angle = std::sqrt(x0 * x0 + y0 * y0 + z0 * z0);
    double bw, sc;
    if (angle < 1e-12) {
      bw = 1.0;
      sc = 0.5;
    } else {
      bw = std::cos(0.5 * angle);
      sc = std::sin(0.5 * angle) / angle;
    }
    const double bx = sc * x0, by = sc * y0, bz = sc * z0;
    const double aw = q_true[0], ax = q_true[1], ay = q_true[2], az = q_true[3];
    const double w = aw * bw - ax * bx - ay * by - az * bz;
    const double x = aw * bx + ax * bw + ay * bz - az * by;
    const double y = aw * by - ax * bz + ay * bw + az * bx;
    const double z = aw * bz + ax * by - ay * bx + az * bw;
    const double r = std::sqrt(w * w + x * x + y * y + z * z);
    q = {w / r, x / r, y / r, z / r};
    stamp = t;
  }
};

/// Joint encoders (sensors.JointEncoders.read) of k joints; rows of 2k standard normals: angles, rates.
struct Encoders {
  const double* rows = nullptr;
  std::size_t n_rows = 0, next = 0;
  double pos_sd = 0.0, vel_sd = 0.0;
  int n_joints = 0;

  void read(const JointVec& pos, const JointVec& vel, JointVec& pos_out, JointVec& vel_out) {
    const double* n = rows + 2 * n_joints * next++;
    for (int j = 0; j < n_joints; ++j) {
      pos_out[j] = pos[j] + pos_sd * n[j];
      vel_out[j] = vel[j] + vel_sd * n[n_joints + j];
    }
  }
};

/// Delay-compensated position/velocity filter (estimator.VelocityEstimator).
struct VelocityEstimator {
  struct Sample {
    double t, dt;
    Vec3d a_W;
  };
  double q_acc = 0.0, r_pos = 0.0, delay_s = 0.0;
  Vec3d g_n{};
  double t_fused = 0.0, t_state = 0.0, t_imu = 0.0;
  Vec3d p{}, v{};
  double P[3] = {0.0, 0.0, 0.0};
  Vec3d p_W{}, v_W{};
  std::deque<Sample> buf;

  void predict(double t, const Vec3d& accel_B, const std::array<double, 4>& q_WB) {
    const double dt = t - t_imu;
    if (dt <= 0.0) return;
    t_imu = t;
    Sample s{t, dt, {}};
    mju_rotVecQuat(s.a_W.data(), accel_B.data(), q_WB.data());
    for (int a = 0; a < 3; ++a) s.a_W[a] += g_n[a];
    buf.push_back(s);
    const double h = 0.5 * dt * dt;
    for (int a = 0; a < 3; ++a) {
      p_W[a] += v_W[a] * dt + h * s.a_W[a];
      v_W[a] += s.a_W[a] * dt;
    }
  }

  bool correct(double arrival_t, const Vec3d& p_meas) {
    const double stamp = arrival_t - delay_s;
    if (stamp < t_fused) return false;
    while (!buf.empty() && buf.front().t <= stamp + 0.5 * buf.front().dt) {
      const Sample s = buf.front();
      buf.pop_front();
      t_state = s.t;
      const double dt = s.dt;
      const double h = 0.5 * dt * dt;
      for (int a = 0; a < 3; ++a) {
        p[a] += v[a] * dt + h * s.a_W[a];
        v[a] += s.a_W[a] * dt;
      }
      const double p00 = P[0], p01 = P[1], p11 = P[2], q = q_acc;
      P[0] = p00 + 2.0 * dt * p01 + dt * dt * p11 + 0.25 * std::pow(dt, 4.0) * q;
      P[1] = p01 + dt * p11 + 0.5 * std::pow(dt, 3.0) * q;
      P[2] = p11 + dt * dt * q;
    }
    t_fused = stamp;
    const double p00 = P[0], p01 = P[1], p11 = P[2];
    const double s = p00 + r_pos;
    const double k0 = p00 / s, k1 = p01 / s;
    Vec3d dp, dv;
    for (int a = 0; a < 3; ++a) {
      const double innov = p_meas[a] - p[a];
      dp[a] = k0 * innov;
      dv[a] = k1 * innov;
      p[a] += dp[a];
      v[a] += dv[a];
    }
    P[0] = (1.0 - k0) * p00;
    P[1] = (1.0 - k0) * p01;
    P[2] = p11 - k1 * p01;
    const double tau = t_imu - t_state;
    for (int a = 0; a < 3; ++a) {
      p_W[a] += dp[a] + dv[a] * tau;
      v_W[a] += dv[a];
    }
    return true;
  }
};

}  // namespace pregme::sim
