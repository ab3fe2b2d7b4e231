// One closed-loop trial in compiled code, against MuJoCo's C API: the loop of
// pregme/sim/runner.py (_fly_python) written out in C++, with the same boundaries, the same
// order of work at each boundary and the same arithmetic, so that both runners fly the same
// trial. Set-up (model, reset, sensors' first samples, the controller's reset, the random draws)
// and the scripted events (grasp, release) stay in Python: run() returns at each event's step and
// is called again after it.
//
// Timing, as in runner.py: physics every step; arm references every arm_div steps; IMU, the
// velocity estimator and arrived mocap frames every imu_div steps; mocap frames taken on their own
// schedule; the controller every ctrl_div steps; truth, stop checks and recording every rec_div
// steps. Between two boundaries the physics advances in one go (mj_step n times, commands held).
//
// Frames: MuJoCo's world is z-up (FLU body); everything recorded is NED/FRD, converted here with
// C = diag(1, -1, -1) on vectors and (1, 1, -1, -1) on quaternions (pregme/sim/frames.py).
//
// N rotors (4 <= N <= kMaxRotors) and k arm joints (0 <= k <= kMaxArmJoints) at run time: every
// per-rotor and per-joint array is fixed-size (no heap in the step) and only its first N or k
// entries are read or written.
#pragma once

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "controllers.hpp"
#include "references.hpp"
#include "sensors.hpp"

namespace pregme::sim {

/// How a run() call ended; the Python side turns the code into the runner's status and message.
enum StopCode {
  kRunning = 0,      // not stopped (internal)
  kFinished = 1,     // flew to n_steps
  kEventDue = 2,     // a scripted event is due at the current step: handle it, call run() again
  kBadCommand = 3,   // the controller returned a non-finite rotor thrust (value: the thrust)
  kNonFinite = 4,    // non-finite state at a controller tick or a record
  kMujocoWarn = 5,   // MuJoCo's bad-state warnings
  kFloorContact = 6, // a vehicle geom touched the floor (index: the vehicle's geom)
  kTooLow = 7,       // base below crash_height_m (value: the height)
  kTilt = 8,         // tilt beyond max_tilt_deg
  kRate = 9,         // body rate beyond max_rate_rad_s (value: the rate)
  kFlyaway = 10,     // farther than flyaway_err_m from the reference (value: the distance)
  kBadArmRef = 11,   // an arm reference outside the joint ranges or non-finite (index: the joint)
  kStreamEnd = 12,   // a pre-drawn random stream ran out (a bug on the Python side, never a flight)
  kFaultDue = 13,    // a payload fault acts in this controller tick: Python does it, then run() again
  kBadShape = 14,    // the controller returned a number of rotor thrusts other than N (index: how many)
};

/// A recorded series: its row-major storage and its row width (runner._SERIES).
struct Series {
  double* data = nullptr;
  int width = 0;
  bool present() const { return data != nullptr; }
  double* row(long i) const { return data + i * width; }
};

/// Everything about the plant the loop needs (indices into MuJoCo's arrays, vehicle numbers).
template <int N>
constexpr std::array<double, N> ones() {
  std::array<double, N> a{};
  for (auto& x : a) x = 1.0;
  return a;
}

struct PlantLayout {
  int n_rotors = 4, n_joints = 0;
  int base_body = 0, ee_site = -1, ee_body = -1;  // ee: -1 without an arm
  int qadr[kMaxArmJoints]{}, dadr[kMaxArmJoints]{};
  int rotor_ctrl[kMaxRotors]{}, rotor_act[kMaxRotors]{}, rotor_actuator[kMaxRotors]{};
  int joint_ctrl[kMaxArmJoints]{}, ff_ctrl[kMaxArmJoints]{};
  double kd[kMaxArmJoints]{};
  double jrange_lo[kMaxArmJoints]{}, jrange_hi[kMaxArmJoints]{};
  double thrust_lo[kMaxRotors]{}, thrust_hi[kMaxRotors]{};  // per rotor
  bool lag_asymmetric = false;
  double mass_total = 1.0;
  double inertia[9]{}, inertia_inv[9]{};         // row-major 3x3
  double torque_map[3 * kMaxRotors]{};           // row-major 3xN
  bool tilted = false;                           // some rotor's axis is not -z_B: T = sum of -a_z f
  double axis_down[kMaxRotors]{};                // -a_z of each rotor's axis, FRD (tilted only)
  std::vector<unsigned char> floor_geom, vehicle_geom;       // per geom
  std::vector<int> object_root_body;                         // objects of the scene, recorded as obj_*
  double tau_up_i[kMaxRotors]{}, tau_down_i[kMaxRotors]{};   // per rotor (a profile's spread)
};

/// A plant profile's effects in the command path and the arm servos (Plant._effects_command,
/// Plant._servo_reference): the same operations in the same order.
struct PlantEffects {
  bool cmd = false;    // thrust curve, battery, rotor spread or rotor drag: the command path has work
  std::array<double, kMaxRotors> gain0 = ones<kMaxRotors>(), gain = ones<kMaxRotors>();
  double battery0 = 0.0, sag_per_s = 0.0, curve = 0.0, thrust_hover = 1.0, k_thrust = 1.0;
  int gain_actuator[kMaxRotors]{};
  // Aerodynamics (Plant._apply_aero): rotor drag (k_d, k_z, flapping lever; rotor positions from
  // the centre of mass), frame drag per body (1/2 rho C_d A), downwash points (body, geom,
  // offset in the geom frame, area) with the rotor positions in the base frame, the bodies pushed,
  // 1/2 rho C_d and the wake's constants.
  bool aero = false, rotor_drag = false;
  double aero_t = -std::numeric_limits<double>::infinity(), aero_period = 0.004;
  double kd = 0.0, kz = 0.0, lever = 0.0, rotors_com[3 * kMaxRotors]{};
  struct Drag {
    int body;
    double coef;
  };
  std::vector<Drag> frame;
  struct Point {
    int body, geom;
    double off[3], area;
  };
  std::vector<Point> dw_points;
  std::vector<int> bodies;
  double dw_rotor[3 * kMaxRotors]{}, dw_qcoef = 0.0, wake_r = 0.0, wake_edge = 1.0, rotor_r2 = 1.0, vh_factor = 0.0;
  std::vector<double> acc;  // 6 per body of bodies
  bool servo = false;
  double servo_a = 1.0, servo_half = 0.0;
  double servo_q[kMaxArmJoints]{}, servo_qd[kMaxArmJoints]{}, servo_out[kMaxArmJoints]{};
};

struct Limits {
  double crash_height_m = 0.05, cos_tilt_min = 0.0, max_rate = 30.0, flyaway_err_m = 3.0;
};

struct Schedule {
  double dt = 0.001;
  long n_steps = 0;
  int arm_div = 4, imu_div = 4, ctrl_div = 4, rec_div = 10;
  double yaw = 0.0;
  std::vector<double> manoeuvres;  // start times still to come, s
};

class Trial {
 public:
  // Inputs, set up by the Python side before the first run().
  const mjModel* m = nullptr;
  mjData* d = nullptr;
  PlantLayout plant;
  PlantEffects fx;
  Limits limits;
  Schedule sched;
  Trajectory traj;
  ArmSchedule arm;
  Mocap mocap;
  Imu imu;
  Encoders enc;
  VelocityEstimator est;
  std::unique_ptr<TrialController> ctrl;
  Sensors sd;                // the sensors of the first command (t = 0): set by Python
  Series series[34];         // runner._SERIES order; see kSeriesNames
  std::vector<Series> object_series;  // per object: p, q, held
  long n_rec = 0;            // rows every series has room for
  int held_object = -1;      // index into plant.object_root_body, -1 none (set by Python after events)
  long k_event = 0;          // step of the next scripted event (n_steps + 1: none)
  long k_fault_event = std::numeric_limits<long>::max();  // controller tick of the next payload fault

  // Faults in flight (pregme/sim/faults.py), as far as they are known ahead of time; the Python
  // side tabulates them (nullptr: none). Per controller tick (row k / ctrl_div - 1, faultTickWidth()):
  // imu_valid, rotor efficiency (N), joint stuck (k: 0 free, 1 held, 2 held from this tick's angle). Per IMU sample
  // (row k / imu_div - 1): the burst's gyro SD, then 6 standard normals (gyro, accel).
  // Per record row: how many faults act.
  static constexpr int kBurstWidth = 7;
  int faultTickWidth() const { return 1 + plant.n_rotors + plant.n_joints; }
  const double* fault_tick = nullptr;
  const double* imu_burst = nullptr;
  const double* fault_record = nullptr;
  std::size_t n_fault_tick = 0, n_imu_burst = 0, n_fault_record = 0;
  static constexpr double kAccelPerGyroSd = 10.0;  // faults.IMU_ACCEL_PER_GYRO_SD

  // Outputs.
  long k = 0, i_rec = 0;
  int code = kRunning;
  double value = 0.0, t_stop = 0.0;
  int index = -1;
  std::array<double, kMaxRotors> bad_thrust{};
  JointVec joint_ref{};

  static constexpr const char* kSeriesNames[34] = {
      "t", "p", "v", "q", "omega", "p_d", "v_d", "a_d", "err", "rho_p", "beta_p", "rho_q", "beta_q",
      "q_err_v", "T", "tau", "rotor_thrust", "T_cmd", "tau_cmd", "rotor_cmd", "joint_pos", "joint_ref",
      "ee_vel_rel", "ee_acc_rel", "delta_v", "delta_w", "delta_hat_v", "delta_hat_w", "v_est", "p_meas",
      "mocap_stamp", "mocap_valid", "ctrl_status", "fault_active"};
  static constexpr int kRotorWidth = -1, kJointWidth = -2;  // N, k
  static constexpr int kSeriesWidths[34] = {1, 3, 3, 4, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 1, 3, kRotorWidth,
                                            1, 3, kRotorWidth, kJointWidth, kJointWidth, 3, 3, 3, 3, 3, 3, 3, 3, 1, 1, 1, 1};
  int seriesWidth(int series_index) const {
    const int w = kSeriesWidths[series_index];
    return w == kRotorWidth ? plant.n_rotors : w == kJointWidth ? plant.n_joints : w;
  }

  ~Trial() {
    if (kin_) mj_deleteData(kin_);
  }

  /// Allocate the scratch buffers (after m, d and the layout are set).
  void prepare() {
    jacp_.assign(3 * m->nv, 0.0);
    jacr_.assign(3 * m->nv, 0.0);
    jacp_dot_.assign(3 * m->nv, 0.0);
    if (!plant.object_root_body.empty() && !kin_) kin_ = mj_makeData(m);
  }

  /// The first command (t = 0, with the sensors of the controller's reset) and the first record.
  int start() {
    if (n_rec < 1) return stop(kStreamEnd, 0.0);
    Ref ref = reference(0.0, false);  // reset() has started the manoeuvre
    if (!command(0.0, sd, ref)) return code;
    Truth tr = truth(false);
    record(0, 0.0, tr, true, ref);
    i_rec = 1;
    return kRunning;
  }

  /// Fly until the end, a stop, or the next scripted event's step. Returns the StopCode.
  int run() {
    const Schedule& s = sched;
    const double dt = s.dt;
    const long never = s.n_steps + 1;
    long k_mocap = mocap.nextStep(never);
    if (resume_tick_) {  // the rest of the controller tick a payload fault interrupted, and its record
      resume_tick_ = false;
      const double t = k * dt;
      if (const int c = ctrlTickRest(t, resume_new_man_); c != kRunning) return c;
      if (k % s.rec_div == 0) {
        if (const int c = recordBoundary(t); c != kRunning) return c;
      }
    }
    while (k < s.n_steps) {
      if (k >= k_event) return code = kEventDue;
      const double t_prev = k * dt;
      if (k % s.arm_div == 0 && !setArmReference(t_prev)) return code;
      long k_next = std::min(s.n_steps, std::min(k_mocap, k_event));
      k_next = std::min(k_next, (k / s.arm_div + 1) * s.arm_div);
      k_next = std::min(k_next, (k / s.imu_div + 1) * s.imu_div);
      k_next = std::min(k_next, (k / s.ctrl_div + 1) * s.ctrl_div);
      k_next = std::min(k_next, (k / s.rec_div + 1) * s.rec_div);
      for (long j = k; j < k_next; ++j) mj_step(m, d);
      k = k_next;
      const double t = k * dt;
      if (k >= k_mocap) {
        if (mocap.next >= mocap.capture_step.size()) return stop(kStreamEnd, t);
        mocap.capture(t, position());
        k_mocap = mocap.nextStep(never);
      }
      if (k % s.imu_div == 0) {
        Vec3d w, sf;
        double q[4];
        imuTruth(q, w, sf);
        if (imu.next >= imu.n_rows || (imu.vib && imu.next >= imu.n_vib)) return stop(kStreamEnd, t);
        imu.sample(t, q, w, sf);
        if (imu_burst) {
          const std::size_t row = static_cast<std::size_t>(k / s.imu_div - 1);
          if (row >= n_imu_burst) return stop(kStreamEnd, t);
          const double* b = imu_burst + kBurstWidth * row;
          const double burst_sd = b[0];
          if (burst_sd > 0.0) {
            for (int a = 0; a < 3; ++a) {
              imu.gyro[a] = imu.gyro[a] + burst_sd * b[1 + a];
              imu.accel[a] = imu.accel[a] + kAccelPerGyroSd * burst_sd * b[4 + a];
            }
          }
        }
        est.predict(t, imu.accel, imu.q);
        while (!mocap.pending.empty() && mocap.pending.front().arrival <= t + 1e-12) {
          const MocapFrame f = mocap.pending.front();
          mocap.pending.pop_front();
          mocap.latest = f;
          est.correct(t, f.p);  // received now; the filter assumes the nominal delay
          mocap_new = true;
        }
      }
      if (k % s.ctrl_div == 0) {
        double sum = 0.0;
        for (int i = 0; i < 7; ++i) sum += d->qpos[i];
        for (int i = 3; i < 6; ++i) sum += d->qvel[i];
        if (!std::isfinite(sum)) return stop(kNonFinite, t);
        if (badWarnings()) return stop(kMujocoWarn, t);
        bool new_man = false;
        while (!sched.manoeuvres.empty() && sched.manoeuvres.front() <= t + 1e-9) {
          sched.manoeuvres.erase(sched.manoeuvres.begin());
          new_man = true;
        }
        if (k >= k_fault_event) {  // a payload fault acts in this tick: Python does it, then resume()
          if (k % s.rec_div == 0) {  // the record's truth is the step's, before Python's mj_forward
            held_truth_ = truth(true);
            have_held_truth_ = true;
          }
          resume_new_man_ = new_man;
          resume_tick_ = true;
          return code = kFaultDue;
        }
        if (const int c = ctrlTickRest(t, new_man); c != kRunning) return c;
      }
      if (k % s.rec_div == 0) {
        if (const int c = recordBoundary(t); c != kRunning) return c;
      }
    }
    return code = kFinished;
  }

 private:
  struct Truth {
    Vec3d p, v, omega, tau, delta_v, delta_w, ee_v, ee_a;
    std::array<double, 4> q;
    std::array<double, kMaxRotors> f;
    double T;
  };

  Command cmd_{};
  bool have_cmd_ = false;
  bool mocap_new = false;  // a frame arrived since the last controller tick (kept across run() calls)
  std::array<double, kMaxRotors> efficiency_ = ones<kMaxRotors>();  // motor_loss: command factor per rotor
  bool stuck_[kMaxArmJoints]{};                            // joint_stuck: held joints and their angles
  double stuck_angle_[kMaxArmJoints]{};
  mjData* kin_ = nullptr;
  std::vector<double> jacp_, jacr_, jacp_dot_;

  int stop(int c, double t) {
    t_stop = t;
    return code = c;
  }

  bool resume_tick_ = false, resume_new_man_ = false, have_held_truth_ = false;
  Truth held_truth_{};

  /// The controller tick after the stop checks and manoeuvres: faults' tick, encoders, command.
  int ctrlTickRest(double t, bool new_man) {
    const Schedule& s = sched;
    const int nj = plant.n_joints;
    JointVec jp{}, jv{}, jp_true{}, jv_true{};
    for (int j = 0; j < nj; ++j) {
      jp_true[j] = d->qpos[plant.qadr[j]];
      jv_true[j] = d->qvel[plant.dadr[j]];
    }
    bool imu_valid = true;
    if (fault_tick) {  // FaultInjector.tick(t): efficiency and stuck joints for this tick
      const std::size_t row = static_cast<std::size_t>(k / s.ctrl_div - 1);
      if (row >= n_fault_tick) return stop(kStreamEnd, t);
      const double* f = fault_tick + faultTickWidth() * row;
      const int nr = plant.n_rotors;
      imu_valid = f[0] != 0.0;
      for (int i = 0; i < nr; ++i) efficiency_[i] = f[1 + i];
      const double* st = f + 1 + nr;
      for (int j = 0; j < nj; ++j) {  // 0: free; 1: held (from now on if not yet); 2: held from now
        if (st[j] != 0.0) {
          if (!stuck_[j] || st[j] == 2.0) stuck_angle_[j] = jp_true[j];
          stuck_[j] = true;
        } else {
          stuck_[j] = false;
        }
      }
    }
    if (enc.n_joints > 0 && enc.next >= enc.n_rows) return stop(kStreamEnd, t);
    enc.read(jp_true, jv_true, jp, jv);
    Sensors now = sensors(t, mocap_new, jp, jv);
    now.imu_valid = imu_valid;
    if (!command(t, now, reference(t, new_man))) return code;
    mocap_new = false;
    return kRunning;
  }

  /// The record boundary: truth, stop checks, one row of every series.
  int recordBoundary(double t) {
    if (i_rec >= n_rec) return stop(kStreamEnd, t);
    const Truth tr = have_held_truth_ ? held_truth_ : truth(true);
    have_held_truth_ = false;
    const Ref r = reference(t, false);
    const int c = check(t, tr, r);
    record(i_rec, t, tr, true, r);
    ++i_rec;
    return c != kRunning ? stop(c, t) : kRunning;
  }

  Ref reference(double t, bool new_manoeuvre) const {
    Ref r;
    traj(t, r.p_W, r.v_W, r.a_W);
    r.yaw = sched.yaw;
    r.new_manoeuvre = new_manoeuvre;
    return r;
  }

  Sensors sensors(double t, bool new_frame, const JointVec& jp, const JointVec& jv) const {
    Sensors s;
    s.t = t;
    s.p_W = mocap.latest.p;
    s.v_W = est.v_W;
    s.q_WB = imu.q;
    s.omega_B = imu.gyro;
    s.accel_B = imu.accel;
    s.setJoints(jp.data(), jv.data(), plant.n_joints);
    s.mocap_stamp = mocap.latest.stamp;
    s.mocap_new = new_frame;
    s.mocap_valid = mocap.valid(t);
    s.imu_valid = true;
    return s;
  }

  Vec3d position() const { return {d->qpos[0], -d->qpos[1], -d->qpos[2]}; }

  bool badWarnings() const {
    return d->warning[mjWARN_BADQPOS].number || d->warning[mjWARN_BADQVEL].number ||
           d->warning[mjWARN_BADQACC].number;
  }

  /// runner.command: the controller's update, checked, then Plant.set_rotor_commands.
  bool command(double t, const Sensors& s, const Ref& r) {
    Command c;
    ctrl->update(s, r, sched.ctrl_div * sched.dt, c);
    const auto& f = c.rotor_thrust;
    const int nr = plant.n_rotors;
    if (c.n_rotors != nr) {
      index = c.n_rotors;
      stop(kBadShape, t);
      return false;
    }
    double sum = 0.0;  // in index order, as the Python runner's sum()
    for (int i = 0; i < nr; ++i) sum += f[i];
    if (!std::isfinite(sum)) {
      bad_thrust = f;
      stop(kBadCommand, t);
      return false;
    }
    cmd_ = c;
    have_cmd_ = true;
    for (int i = 0; i < nr; ++i) {
      const double e = fault_tick ? f[i] * efficiency_[i] : f[i];  // motor_loss scales the command
      const double lo = plant.thrust_lo[i], hi = plant.thrust_hi[i];
      double u = std::min(std::max(e, lo), hi);
      if (fx.cmd && fx.curve != 0.0)  // the plant's thrust curve against the controller's
        u = std::min(std::max(u * (1.0 + fx.curve * (u / fx.thrust_hover - 1.0)), lo), hi);
      d->ctrl[plant.rotor_ctrl[i]] = u;
      if (plant.lag_asymmetric) {
        m_dynprm(plant.rotor_actuator[i]) = u >= d->act[plant.rotor_act[i]] ? plant.tau_up_i[i] : plant.tau_down_i[i];
      }
    }
    if (fx.cmd) effectsCommand();
    return true;
  }

  /// Plant._effects_command after the thrust curve: the battery's factor now, each rotor's gain
  /// (its thrust per command), and the rotor speeds the drag actuators read.
  void effectsCommand() {
    const double f = 1.0 - fx.battery0 - fx.sag_per_s * d->time;
    mjModel* mm = const_cast<mjModel*>(m);
    for (int i = 0; i < plant.n_rotors; ++i) {
      fx.gain[i] = fx.gain0[i] * f;
      mm->actuator_gainprm[fx.gain_actuator[i] * mjNGAIN] = fx.gain[i];
    }
    if (fx.aero && d->time - fx.aero_t >= fx.aero_period - 1e-9) {  // Plant._effects_command: at most at 250 Hz
      fx.aero_t = d->time;
      aero();
    }
  }

  /// The wrench being summed for ``body`` (one of fx.bodies).
  double* accOf(int body) {
    std::size_t i = 0;
    while (fx.bodies[i] != body) ++i;
    return fx.acc.data() + 6 * i;
  }

  /// Plant._apply_aero: rotor drag, frame drag and the wake's force, summed per body into xfrc_applied.
  void aero() {
    const double* R = d->xmat + 9 * plant.base_body;
    const int nr = plant.n_rotors;
    double T[kMaxRotors];
    for (int i = 0; i < nr; ++i) T[i] = d->act[plant.rotor_act[i]] * fx.gain[i];
    std::vector<double>& acc = fx.acc;
    std::fill(acc.begin(), acc.end(), 0.0);
    if (fx.rotor_drag) {
      const double* v = d->qvel;
      const double* w = d->qvel + 3;
      double vb[3];
      for (int i = 0; i < 3; ++i) vb[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2];
      double F[3] = {0.0, 0.0, 0.0}, tau[3] = {0.0, 0.0, 0.0};
      for (int i = 0; i < nr; ++i) {
        const double rx = fx.rotors_com[3 * i], ry = fx.rotors_com[3 * i + 1], rz = fx.rotors_com[3 * i + 2];
        const double pz = rz + fx.lever;
        const double om = std::sqrt(std::max(T[i], 0.0) / (fx.gain0[i] * fx.k_thrust));
        const double ux = vb[0] + (w[1] * pz - w[2] * ry);
        const double uy = vb[1] + (w[2] * rx - w[0] * pz);
        const double uz = vb[2] + (w[0] * ry - w[1] * rx);
        const double fxx = -fx.kd * om * ux, fyy = -fx.kd * om * uy, fzz = -fx.kz * om * uz;
        F[0] += fxx;
        F[1] += fyy;
        F[2] += fzz;
        tau[0] += ry * fzz - pz * fyy;
        tau[1] += pz * fxx - rx * fzz;
        tau[2] += rx * fyy - ry * fxx;
      }
      double* out = accOf(plant.base_body);
      for (int i = 0; i < 3; ++i) {
        out[i] += R[3 * i] * F[0] + R[3 * i + 1] * F[1] + R[3 * i + 2] * F[2];
        out[3 + i] += R[3 * i] * tau[0] + R[3 * i + 1] * tau[1] + R[3 * i + 2] * tau[2];
      }
    }
    for (const auto& fr : fx.frame) {
      double res[6];
      mj_objectVelocity(m, d, mjOBJ_BODY, fr.body, res, 0);
      const double vx = res[3], vy = res[4], vz = res[5];
      const double sp = std::sqrt(vx * vx + vy * vy + vz * vz);
      double* out = accOf(fr.body);
      out[0] += -fr.coef * sp * vx;
      out[1] += -fr.coef * sp * vy;
      out[2] += -fr.coef * sp * vz;
    }
    const double* x0 = d->xpos + 3 * plant.base_body;
    double vh[kMaxRotors];
    for (int i = 0; i < nr; ++i) vh[i] = std::sqrt(std::max(T[i], 0.0) * fx.vh_factor);
    for (const auto& pt : fx.dw_points) {
      const double* gm = d->geom_xmat + 9 * pt.geom;
      const double* gp = d->geom_xpos + 3 * pt.geom;
      double p[3], dx[3], r[3];
      for (int i = 0; i < 3; ++i) p[i] = gp[i] + gm[3 * i] * pt.off[0] + gm[3 * i + 1] * pt.off[1] + gm[3 * i + 2] * pt.off[2];
      for (int i = 0; i < 3; ++i) dx[i] = p[i] - x0[i];
      for (int i = 0; i < 3; ++i) r[i] = R[i] * dx[0] + R[3 + i] * dx[1] + R[6 + i] * dx[2];
      double total = 0.0;
      for (int i = 0; i < nr; ++i) {
        const double rx = fx.dw_rotor[3 * i], ry = fx.dw_rotor[3 * i + 1], rz = fx.dw_rotor[3 * i + 2];
        const double dz = rz - r[2];
        if (dz <= 0.0) continue;
        const double hx = r[0] - rx, hy = r[1] - ry;
        double w = (fx.wake_r + fx.wake_edge - std::sqrt(hx * hx + hy * hy)) / (2.0 * fx.wake_edge);
        if (w <= 0.0) continue;
        w = std::min(w, 1.0);
        const double v = vh[i] * (1.0 + dz / std::sqrt(dz * dz + fx.rotor_r2));
        total += fx.dw_qcoef * pt.area * v * v * w;
      }
      if (total == 0.0) continue;
      const double f[3] = {-total * R[2], -total * R[5], -total * R[8]};
      const double* c = d->xipos + 3 * pt.body;
      const double a[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
      double* out = accOf(pt.body);
      out[0] += f[0];
      out[1] += f[1];
      out[2] += f[2];
      out[3] += a[1] * f[2] - a[2] * f[1];
      out[4] += a[2] * f[0] - a[0] * f[2];
      out[5] += a[0] * f[1] - a[1] * f[0];
    }
    for (std::size_t i = 0; i < fx.bodies.size(); ++i)
      for (int a = 0; a < 6; ++a) d->xfrc_applied[6 * fx.bodies[i] + a] = acc[6 * i + a];
  }

  double& m_dynprm(int actuator) const {
    // Plant.set_rotor_commands writes the lag's time constant into the model (q940's asymmetric lag).
    return const_cast<mjModel*>(m)->actuator_dynprm[actuator * mjNDYN];
  }

  /// Plant.set_arm_reference at trial time t from the arm schedule.
  bool setArmReference(double t) {
    const int nj = plant.n_joints;
    JointVec q{}, qd{};
    arm.reference(t, q, qd);
    for (int j = 0; j < nj; ++j) {
      if (stuck_[j]) {  // joint_stuck: its reference held at the angle it had when the fault began
        q[j] = stuck_angle_[j];
        qd[j] = 0.0;
      }
    }
    for (int j = 0; j < nj; ++j) {
      if (!(q[j] >= plant.jrange_lo[j] && q[j] <= plant.jrange_hi[j]) || !std::isfinite(qd[j])) {
        index = j;
        value = std::isfinite(qd[j]) ? q[j] : qd[j];
        stop(kBadArmRef, t);
        return false;
      }
    }
    joint_ref = q;
    if (fx.servo) {  // Plant._servo_reference: the joint drives' lag and backlash
      const double a = fx.servo_a, b = fx.servo_half;
      for (int j = 0; j < nj; ++j) {
        fx.servo_q[j] = fx.servo_q[j] + a * (q[j] - fx.servo_q[j]);
        fx.servo_qd[j] = fx.servo_qd[j] + a * (qd[j] - fx.servo_qd[j]);
        const double o = std::min(std::max(fx.servo_out[j], fx.servo_q[j] - b), fx.servo_q[j] + b);
        fx.servo_out[j] = std::min(std::max(o, plant.jrange_lo[j]), plant.jrange_hi[j]);
        q[j] = fx.servo_out[j];
        qd[j] = fx.servo_qd[j];
      }
    }
    for (int j = 0; j < nj; ++j) {
      d->ctrl[plant.joint_ctrl[j]] = q[j];
      d->ctrl[plant.ff_ctrl[j]] = plant.kd[j] * qd[j];
    }
    return true;
  }

  /// Plant.imu_truth after a step: (q_WB, omega_B, specific_force_B), NED/FRD.
  void imuTruth(double* q, Vec3d& w, Vec3d& sf) const {
    q[0] = d->qpos[3];
    q[1] = d->qpos[4];
    q[2] = -d->qpos[5];
    q[3] = -d->qpos[6];
    w = {d->qvel[3], -d->qvel[4], -d->qvel[5]};
    const double* R = d->xmat + 9 * plant.base_body;
    const double* g = m->opt.gravity;
    const double a[3] = {d->qacc[0] - g[0], d->qacc[1] - g[1], d->qacc[2] - g[2]};
    // R^T a, each entry summed in index order (numpy's R.T @ a gives the same bits)
    for (int i = 0; i < 3; ++i) {
      const double x = R[i] * a[0] + R[3 + i] * a[1] + R[6 + i] * a[2];
      sf[i] = i == 0 ? x : -x;
    }
  }

  /// Plant._make_truth after a step (stepped) or at reset (not stepped): what the record needs.
  Truth truth(bool stepped) {
    Truth tr{};
    const int nv = m->nv;
    const int b = plant.base_body;
    const double dt = sched.dt;
    std::vector<double>& qvel_pre = qvel_pre_;
    qvel_pre.resize(nv);
    for (int i = 0; i < nv; ++i) qvel_pre[i] = stepped ? d->qvel[i] - dt * d->qacc[i] : d->qvel[i];
    const double* qacc = d->qacc;
    auto acc = [&](int i) { return stepped ? qacc[i] : 0.0; };
    const double* R = d->xmat + 9 * b;  // FLU base to z-up world, row-major
    const int nr = plant.n_rotors;
    for (int i = 0; i < nr; ++i) tr.f[i] = fx.cmd ? d->act[plant.rotor_act[i]] * fx.gain[i] : d->act[plant.rotor_act[i]];
    tr.T = 0.0;
    if (plant.tilted) {
      for (int i = 0; i < nr; ++i) tr.T += plant.axis_down[i] * tr.f[i];
    } else {
      for (int i = 0; i < nr; ++i) tr.T += tr.f[i];
    }
    for (int i = 0; i < 3; ++i) {
      const double* A = plant.torque_map + nr * i;
      double x = 0.0;
      for (int j = 0; j < nr; ++j) x += A[j] * tr.f[j];
      tr.tau[i] = x;
    }
    const double* g = m->opt.gravity;
    const double a_free[3] = {acc(0) - g[0], acc(1) - g[1], acc(2) - g[2]};
    const double Tm = tr.T / plant.mass_total;
    for (int i = 0; i < 3; ++i) {
      const double x = a_free[i] - Tm * R[3 * i + 2];
      tr.delta_v[i] = i == 0 ? x : -x;
    }
    const double omega_pre[3] = {qvel_pre[3], -qvel_pre[4], -qvel_pre[5]};
    const double omega_dot[3] = {acc(3), -acc(4), -acc(5)};
    double Iw[3], gyro[3];
    for (int i = 0; i < 3; ++i) {
      const double* I = plant.inertia + 3 * i;
      Iw[i] = I[0] * omega_pre[0] + I[1] * omega_pre[1] + I[2] * omega_pre[2];
    }
    mju_cross(gyro, omega_pre, Iw);
    const double x[3] = {tr.tau[0] - gyro[0], tr.tau[1] - gyro[1], tr.tau[2] - gyro[2]};
    for (int i = 0; i < 3; ++i) {
      const double* J = plant.inertia_inv + 3 * i;
      tr.delta_w[i] = omega_dot[i] - (J[0] * x[0] + J[1] * x[1] + J[2] * x[2]);
    }
    // End effector relative to the base, base frame (Plant._make_truth); NaN without an arm.
    if (plant.ee_site < 0) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      tr.ee_v = {nan, nan, nan};
      tr.ee_a = {nan, nan, nan};
    } else {
      eeTruth(tr, stepped);
    }
    tr.p = {d->qpos[0], -d->qpos[1], -d->qpos[2]};
    tr.v = {d->qvel[0], -d->qvel[1], -d->qvel[2]};
    tr.q = {d->qpos[3], d->qpos[4], -d->qpos[5], -d->qpos[6]};
    tr.omega = {d->qvel[3], -d->qvel[4], -d->qvel[5]};
    return tr;
  }

  /// The end effector's velocity and acceleration relative to the base (Truth.ee_v, ee_a).
  void eeTruth(Truth& tr, bool stepped) {
    const int nv = m->nv, nj = plant.n_joints;
    const std::vector<double>& qvel_pre = qvel_pre_;
    const double* qacc = d->qacc;
    const double* R = d->xmat + 9 * plant.base_body;
    const double* site = d->site_xpos + 3 * plant.ee_site;
    mj_jacSite(m, d, jacp_.data(), jacr_.data(), plant.ee_site);
    double Jqd[3] = {0, 0, 0}, ee_v[3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < nj; ++j) Jqd[i] += jacp_[i * nv + plant.dadr[j]] * qvel_pre[plant.dadr[j]];
    for (int i = 0; i < 3; ++i) ee_v[i] = R[i] * Jqd[0] + R[3 + i] * Jqd[1] + R[6 + i] * Jqd[2];
    tr.ee_v = {ee_v[0], -ee_v[1], -ee_v[2]};
    if (stepped) {
      mj_jacDot(m, d, jacp_dot_.data(), nullptr, site, plant.ee_body);
      double c[3], y[3] = {0, 0, 0};
      const double w_mj[3] = {qvel_pre[3], qvel_pre[4], qvel_pre[5]};
      mju_cross(c, w_mj, ee_v);
      for (int i = 0; i < 3; ++i) {
        double s1 = 0.0, s2 = 0.0;
        for (int j = 0; j < nj; ++j) {
          s1 += jacp_[i * nv + plant.dadr[j]] * qacc[plant.dadr[j]];
          s2 += jacp_dot_[i * nv + plant.dadr[j]] * qvel_pre[plant.dadr[j]];
        }
        y[i] = s1 + s2;
      }
      for (int i = 0; i < 3; ++i) {
        const double e = R[i] * y[0] + R[3 + i] * y[1] + R[6 + i] * y[2] - c[i];
        tr.ee_a[i] = i == 0 ? e : -e;
      }
    } else {
      tr.ee_a = Vec3d{};
    }
  }
  std::vector<double> qvel_pre_;

  /// runner.check: the stop conditions at a record, in the same order.
  int check(double t, const Truth& tr, const Ref& r) {
    (void)t;
    if (badWarnings()) return kMujocoWarn;
    const double s = ((tr.p[0] + tr.p[1]) + tr.p[2]) + ((tr.v[0] + tr.v[1]) + tr.v[2]) +
                     (((tr.q[0] + tr.q[1]) + tr.q[2]) + tr.q[3]) + ((tr.omega[0] + tr.omega[1]) + tr.omega[2]);
    if (!std::isfinite(s)) return kNonFinite;
    const int ng = m->ngeom;
    for (int c = 0; c < d->ncon; ++c) {
      const int g1 = d->contact[c].geom[0], g2 = d->contact[c].geom[1];
      const bool f1 = g1 >= 0 && g1 < ng && plant.floor_geom[g1];
      const bool f2 = g2 >= 0 && g2 < ng && plant.floor_geom[g2];
      if ((f1 && g2 >= 0 && plant.vehicle_geom[g2]) || (f2 && g1 >= 0 && plant.vehicle_geom[g1])) {
        index = f1 ? g2 : g1;
        return kFloorContact;
      }
    }
    const double height = 0.0 - tr.p[2];
    if (height < limits.crash_height_m) {
      value = height;
      return kTooLow;
    }
    if (1.0 - 2.0 * (tr.q[1] * tr.q[1] + tr.q[2] * tr.q[2]) < limits.cos_tilt_min) return kTilt;
    const double rate = std::sqrt(tr.omega[0] * tr.omega[0] + tr.omega[1] * tr.omega[1] + tr.omega[2] * tr.omega[2]);
    if (rate > limits.max_rate) {
      value = rate;
      return kRate;
    }
    const double e[3] = {tr.p[0] - r.p_W[0], tr.p[1] - r.p_W[1], tr.p[2] - r.p_W[2]};
    const double dist = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    if (dist > limits.flyaway_err_m) {
      value = dist;
      return kFlyaway;
    }
    return kRunning;
  }

  static void put(const Series& s, long i, const double* x) {
    if (!s.present()) return;
    double* row = s.row(i);
    for (int a = 0; a < s.width; ++a) row[a] = x[a];
  }
  static void put1(const Series& s, long i, double x) {
    if (s.present()) *s.row(i) = x;
  }

  /// runner.record: one row of every series.
  void record(long i, double t, const Truth& tr, bool with_cmd, const Ref& r) {
    Series* S = series;
    put1(S[0], i, t);
    put(S[1], i, tr.p.data());
    put(S[2], i, tr.v.data());
    put(S[3], i, tr.q.data());
    put(S[4], i, tr.omega.data());
    put(S[5], i, r.p_W.data());
    put(S[6], i, r.v_W.data());
    put(S[7], i, r.a_W.data());
    const double err[3] = {tr.p[0] - r.p_W[0], tr.p[1] - r.p_W[1], tr.p[2] - r.p_W[2]};
    put(S[8], i, err);
    put1(S[14], i, tr.T);
    put(S[15], i, tr.tau.data());
    put(S[16], i, tr.f.data());
    JointVec jp{};
    for (int j = 0; j < plant.n_joints; ++j) jp[j] = d->qpos[plant.qadr[j]];
    put(S[20], i, jp.data());
    put(S[21], i, joint_ref.data());
    put(S[22], i, tr.ee_v.data());
    put(S[23], i, tr.ee_a.data());
    put(S[24], i, tr.delta_v.data());
    put(S[25], i, tr.delta_w.data());
    put(S[28], i, est.v_W.data());
    put(S[29], i, mocap.latest.p.data());
    put1(S[30], i, mocap.latest.stamp);
    put1(S[31], i, mocap.valid(t) ? 1.0 : 0.0);
    put1(S[33], i, fault_record && static_cast<std::size_t>(i) < n_fault_record ? fault_record[i] : 0.0);
    if (!object_series.empty()) {
      mju_copy(kin_->qpos, d->qpos, m->nq);
      mj_kinematics(m, kin_);
      for (std::size_t o = 0; o < plant.object_root_body.size(); ++o) {
        const int bdy = plant.object_root_body[o];
        const double* xp = kin_->xpos + 3 * bdy;
        const double* xq = kin_->xquat + 4 * bdy;
        const double p[3] = {xp[0], -xp[1], -xp[2]};
        const double q[4] = {xq[0], xq[1], -xq[2], -xq[3]};
        put(object_series[3 * o], i, p);
        put(object_series[3 * o + 1], i, q);
        put1(object_series[3 * o + 2], i, static_cast<int>(o) == held_object ? 1.0 : 0.0);
      }
    }
    if (with_cmd && have_cmd_) {
      put1(S[17], i, cmd_.thrust);
      put(S[18], i, cmd_.torque.data());
      put(S[19], i, cmd_.rotor_thrust.data());
      // log keys in runner._LOG_KEYS order -> series index
      static constexpr int kLogSeries[kNumLogKeys] = {9, 10, 11, 12, 13, 26, 27};
      for (int key = 0; key < kNumLogKeys; ++key)
        if (cmd_.log_mask & (1u << key)) put(S[kLogSeries[key]], i, cmd_.log[key].data());
      put1(S[32], i, cmd_.status);
    }
  }
};

}  // namespace pregme::sim
