// pregme/px4/cascade.hpp — the whole PX4 v1.13 multicopter cascade ("Baseline I"), at its own
// loop rates, from the specification in reference/px4-v1.13-cascade.md:
//
//   position P -> velocity PID -> thrust vector      (PositionControl, on each new position sample)
//   -> bodyzToAttitude -> reduced-attitude P          (AttitudeControl, at att_rate_hz)
//   -> body-rate PID                                  (RateControl, every call = rate loop)
//   -> multirotor mixer, airmode 0                    (MultirotorMixer, every call)
//
// The caller invokes update() at the rate-loop rate (v1.13 multicopter default 800 Hz). Each call
// filters the gyro (2nd-order Butterworth, IMU_GYRO_CUTOFF 40 Hz) and differentiates the
// unfiltered gyro then filters it (IMU_DGYRO_CUTOFF 30 Hz) for the D term, as PX4's
// VehicleAngularVelocity does with no notch filters configured; the filters are designed for the
// measured call rate and redesigned if it changes by more than 10 %. The attitude loop runs when
// 1/att_rate_hz has elapsed; the position loop on each new position sample (or, if the caller
// never flags one for 1.5/pos_rate_hz, on the held sample). The rate integrators read the saturation flags of the
// previous mix, as PX4 does through control_allocator_status.
//
// Modelling choices (v1.13 has more; these are the parts that run in position mode in flight):
//  * hover thrust fixed (MPC_USE_HTE = 0), so the baseline is deterministic; its value is the
//    vehicle's nominal hover thrust, supplied by the caller;
//  * always "in flight": T_min = MPC_THR_MIN, integrators run, no take-off ramp, no landing logic;
//  * yaw-rate feed-forward 0 unless given; no trajectory generator (FlightTasks): the setpoint is
//    used as it comes;
//  * an invalid position input (NaN state) keeps the previous thrust/attitude setpoint and sets
//    status.position_invalid; a non-finite attitude keeps the previous rate setpoint; a
//    non-finite gyro sample is replaced by the previous one.
//
// Sensor validity (CascadeInput::position_valid, position_age, imu_valid; defaults "valid"):
//  * position stale: !position_valid, or position_age (s since the position sample was taken) not
//    in [0, max_position_age]. The position loop does not run (as EKF2 reporting its position
//    invalid): the velocity integrator and the velocity-derivative filter are frozen, the last
//    thrust vector and attitude setpoint are held, status.position_stale is set. The attitude and
//    rate loops go on. At the first non-stale call afterwards the position loop runs at once with
//    the nominal step 1/pos_rate_hz and the velocity-derivative filter restarted (its first output
//    is 0, not the velocity change over the outage): no integrator or D kick.
//  * IMU invalid: !imu_valid. Nothing runs and no filter is fed: the previous motor values are
//    held (level hover thrust with zero torque if none was computed yet), the integrators stay,
//    status.imu_invalid is set (position_stale too if the position is stale). At the first valid
//    call afterwards the filters continue from their state before the gap (no jump in the filtered
//    rate), the first derivative sample is 0 (not the rate change over the gap over one step), and
//    the position loop resumes as after a stale position (it was not run either).
//  Non-finite numbers in a part flagged stale/invalid are never read.
//
// Conventions: world NED, body FRD, Hamilton scalar-first quaternions (pregme/types.hpp); thrust
// and torques normalised as in PX4. Templated on the scalar, no heap, no exceptions.
#pragma once

#include <cmath>
#include <cstdint>

#include "pregme/px4/attitude_control.hpp"
#include "pregme/px4/filters.hpp"
#include "pregme/px4/mixer.hpp"
#include "pregme/px4/position_control.hpp"
#include "pregme/px4/rate_control.hpp"

namespace pregme::px4 {

/// Every parameter but the rotor layout.
template <typename S>
struct CascadeParamsBase {
  PositionControlParams<S> position;
  AttitudeControlParams<S> attitude;
  RateControlParams<S> rate;
  S rate_loop_hz{S(800)};       ///< nominal call rate [Hz] (IMU_GYRO_RATEMAX via rc.mc_defaults)
  S att_rate_hz{S(250)};        ///< attitude loop [Hz] (one vehicle_attitude per IMU integration)
  S pos_rate_hz{S(100)};        ///< position loop if no new-sample flag comes [Hz] (EKF2_PREDICT_US)
  S gyro_cutoff_hz{S(40)};      ///< IMU_GYRO_CUTOFF [Hz]
  S dgyro_cutoff_hz{S(30)};     ///< IMU_DGYRO_CUTOFF [Hz]
  S vel_deriv_cutoff_hz{S(5)};  ///< MPC_VELD_LP [Hz]
  S max_position_age{S(0.1)};   ///< older position samples are stale [s], > 0
};

/// N: rotor count. rotor_pos/rotor_spin give the mixer's scales (mixer.hpp multirotorScales);
/// the N = 4 default is a quad X in PX4 order (PX4's quad_x table), other N must set them.
template <typename S, int N = kNumRotors>
struct CascadeParams : CascadeParamsBase<S> {
  Eigen::Matrix<S, N, 3> rotor_pos{defaultRotorPos<S, N>()};  ///< FRD [m] from the centre of mass, rows
  VecN<S, N> rotor_spin{defaultRotorSpin<S, N>()};             ///< +1 CCW seen from above
};

/// Everything the cascade reads at one call. Setpoint entries may be NaN (PX4 semantics).
template <typename S>
struct CascadeInput {
  Vec3<S> pos{Vec3<S>::Zero()};      ///< position estimate, NED [m]
  Vec3<S> vel{Vec3<S>::Zero()};      ///< velocity estimate, NED [m/s]
  Vec4<S> q{S(1), S(0), S(0), S(0)}; ///< attitude estimate q_WB
  Vec3<S> gyro{Vec3<S>::Zero()};     ///< raw body rate, FRD [rad/s]
  bool position_new{true};           ///< a new position/velocity sample arrived
  Vec3<S> pos_sp{Vec3<S>::Zero()};
  Vec3<S> vel_sp{Vec3<S>::Zero()};   ///< feed-forward velocity [m/s]
  Vec3<S> acc_sp{Vec3<S>::Zero()};   ///< feed-forward acceleration [m/s²]
  S yaw_sp{S(0)};                    ///< [rad]; NaN = hold the current yaw
  S yawspeed_sp{S(0)};               ///< feed-forward about world z [rad/s]; NaN = none
  bool position_valid{true};         ///< position/velocity usable (false: stale, not read)
  S position_age{S(0)};              ///< s since the position sample was taken, >= 0
  bool imu_valid{true};              ///< attitude and gyro usable (false: not read, command held)
};

template <typename S, int N = kNumRotors>
struct CascadeStatus {
  VecN<S, N> motors{VecN<S, N>::Zero()};   ///< mixer outputs o_i in [0, 1], rotor order
  Vec3<S> torque_sp{Vec3<S>::Zero()};      ///< rate-loop output (normalised, before the mixer)
  S thrust_sp{S(0)};                       ///< normalised collective |T|
  Vec3<S> thr_sp_W{Vec3<S>::Zero()};       ///< normalised thrust vector, NED
  Vec4<S> q_sp{S(1), S(0), S(0), S(0)};    ///< attitude setpoint
  Vec3<S> rate_sp{Vec3<S>::Zero()};        ///< body-rate setpoint [rad/s]
  Vec3<S> gyro_filtered{Vec3<S>::Zero()};  ///< [rad/s]
  Vec3<S> ang_accel{Vec3<S>::Zero()};      ///< filtered angular acceleration [rad/s²]
  Vec3<S> vel_int{Vec3<S>::Zero()};        ///< velocity integrator [m/s²]
  Vec3<S> rate_int{Vec3<S>::Zero()};       ///< rate integrator [-]
  MixerSaturation saturation;
  bool position_ran{false}, attitude_ran{false};
  bool position_invalid{false};
  bool position_stale{false};              ///< this call: position stale, position loop frozen
  bool imu_invalid{false};                 ///< this call: IMU invalid, motors held
  std::uint32_t position_stale_count{0};   ///< calls with a stale position since reset
  std::uint32_t imu_invalid_count{0};      ///< calls with an invalid IMU since reset
};

template <typename S, int N = kNumRotors>
class Cascade {
 public:
  using Params = CascadeParams<S, N>;
  static constexpr int kRotors = N;

  explicit Cascade(const CascadeParams<S, N>& p = {}) { setParams(p); }

  /// Returns false when the rotor layout cannot produce roll, pitch, yaw and thrust
  /// independently (mixer.hpp); ok() is then false and the motors stay at 0.
  bool setParams(const CascadeParams<S, N>& p) {
    p_ = p;
    MixerScales<S, N> sc;
    ok_ = multirotorScales<S, N>(p.rotor_pos, p.rotor_spin, sc);
    mixer_ = MultirotorMixer<S, N>(ok_ ? sc : MixerScales<S, N>{});
    pos_.setParams(p.position);
    att_.setParams(p.attitude);
    rate_.setParams(p.rate);
    vel_deriv_.setCutoff(p.vel_deriv_cutoff_hz);
    designFilters(p.rate_loop_hz);
    return ok_;
  }
  const CascadeParams<S, N>& params() const { return p_; }
  bool ok() const { return ok_; }

  /// Start from the first measurement: filters at steady state, integrators cleared, hover
  /// setpoint (level at the current yaw, hover thrust) until the first position update.
  void reset(const CascadeInput<S>& in) {
    pos_.reset();
    rate_.reset();
    vel_deriv_.reset();
    const Vec3<S> w = in.gyro.allFinite() ? in.gyro : Vec3<S>::Zero();
    gyro_lpf_.reset(w);
    dgyro_lpf_.reset(Vec3<S>::Zero());
    gyro_prev_ = w;
    st_ = {};
    st_.thrust_sp = p_.position.hover_thrust;
    st_.thr_sp_W = Vec3<S>(S(0), S(0), -p_.position.hover_thrust);
    const S yaw = in.q.allFinite() ? yawOf(in.q) : S(0);
    st_.q_sp = quatFromRotation<S>(bodyzToAttitude<S>(Vec3<S>(S(0), S(0), S(1)), yaw));
    since_att_ = since_pos_ = S(0);
    first_ = true;
    position_resume_ = imu_resume_ = false;
  }

  /// One rate-loop tick, dt [s] after the previous one. Returns the motor values in [0, 1].
  const CascadeStatus<S, N>& update(const CascadeInput<S>& in, S dt) {
    dt = std::clamp(dt, S(0.000125), S(0.02));  // the rate loop's dt clamp
    if (std::abs(S(1) / dt - gyro_lpf_.sampleRate()) > S(0.1) * gyro_lpf_.sampleRate()) {
      designFilters(S(1) / dt);
    }
    since_att_ += dt;
    since_pos_ += dt;
    st_.position_ran = st_.attitude_ran = false;
    st_.position_stale = !in.position_valid || !(in.position_age >= S(0)) ||
                         !(in.position_age <= p_.max_position_age);
    st_.imu_invalid = !in.imu_valid;
    if (st_.position_stale) ++st_.position_stale_count;
    if (st_.imu_invalid) {
      // Hold: no loop runs, no filter sees the sample; both resume as after an outage.
      ++st_.imu_invalid_count;
      if (first_) {
        st_.motors = mixer_.mix(S(0), S(0), S(0), st_.thrust_sp);
        st_.saturation = mixer_.saturation();
      }
      position_resume_ = imu_resume_ = true;
      first_ = false;
      return st_;
    }

    // Position loop: on each new sample (or at pos_rate_hz without flags), not on a stale one.
    if (st_.position_stale) {
      position_resume_ = true;
    } else {
      const bool pos_due = first_ || position_resume_ || in.position_new || since_pos_ >= S(1.5) / p_.pos_rate_hz;
      if (pos_due) {
        S dt_pos = first_ ? S(1) / p_.pos_rate_hz : std::clamp(since_pos_, S(0.002), S(0.04));
        if (position_resume_) {
          vel_deriv_.reset();  // its first output is 0, not the velocity change over the outage
          dt_pos = S(1) / p_.pos_rate_hz;
          position_resume_ = false;
        }
        runPosition(in, dt_pos);
        since_pos_ = S(0);
      }
    }
    if (imu_resume_) {
      // No derivative across the gap: the first difference after it is 0.
      if (in.gyro.allFinite()) gyro_prev_ = in.gyro;
      imu_resume_ = false;
    }
    // Attitude loop.
    const bool q_ok = in.q.allFinite() && in.q.norm() > S(0.5);
    if (q_ok && (first_ || since_att_ >= S(1) / p_.att_rate_hz - S(0.5) * dt)) {
      st_.rate_sp = att_.update(in.q, st_.q_sp, in.yawspeed_sp);
      st_.attitude_ran = true;
      since_att_ = S(0);
    }
    // Rate loop: gyro filters, PID with last mix's saturation, mixer.
    const Vec3<S> gyro = in.gyro.allFinite() ? in.gyro : gyro_prev_;
    st_.gyro_filtered = gyro_lpf_.apply(gyro);
    st_.ang_accel = dgyro_lpf_.apply(Vec3<S>((gyro - gyro_prev_) / dt));
    gyro_prev_ = gyro;
    const MixerSaturation& sat = mixer_.saturation();
    rate_.setSaturation(Eigen::Matrix<bool, 3, 1>(sat.roll_pos, sat.pitch_pos, sat.yaw_pos),
                        Eigen::Matrix<bool, 3, 1>(sat.roll_neg, sat.pitch_neg, sat.yaw_neg));
    st_.torque_sp = rate_.update(st_.gyro_filtered, st_.rate_sp, st_.ang_accel, dt, false);
    st_.motors = mixer_.mix(st_.torque_sp(0), st_.torque_sp(1), st_.torque_sp(2), st_.thrust_sp);
    st_.saturation = mixer_.saturation();
    st_.rate_int = rate_.integral();
    st_.vel_int = pos_.velocityIntegral();
    first_ = false;
    return st_;
  }

  const CascadeStatus<S, N>& status() const { return st_; }
  const PositionControl<S>& position() const { return pos_; }
  const MultirotorMixer<S, N>& mixer() const { return mixer_; }

 private:
  static S yawOf(const Vec4<S>& q) {
    return std::atan2(S(2) * (q(0) * q(3) + q(1) * q(2)), S(1) - S(2) * (q(2) * q(2) + q(3) * q(3)));
  }

  void designFilters(S fs) {
    gyro_lpf_.design(fs, p_.gyro_cutoff_hz);
    dgyro_lpf_.design(fs, p_.dgyro_cutoff_hz);
  }

  void runPosition(const CascadeInput<S>& in, S dt_pos) {
    const Vec3<S> vel_dot = vel_deriv_.update(in.vel, dt_pos);
    const bool ok = pos_.update(in.pos, in.vel, vel_dot, in.pos_sp, in.vel_sp, in.acc_sp, dt_pos);
    st_.position_invalid = !ok;
    if (!ok) return;  // keep the previous setpoint
    const Vec3<S> thr = pos_.status().thr_sp;
    // ψ_sp = current yaw if NaN.
    S yaw_sp = std::isfinite(in.yaw_sp) ? in.yaw_sp : yawOf(in.q);
    if (!std::isfinite(yaw_sp)) yaw_sp = yawOf(st_.q_sp);  // no attitude either: keep the heading
    st_.thr_sp_W = thr;
    st_.thrust_sp = thr.norm();
    st_.q_sp = quatFromRotation<S>(bodyzToAttitude<S>(Vec3<S>(-thr), yaw_sp));
    st_.position_ran = true;
  }

  CascadeParams<S, N> p_;
  bool ok_{false};
  PositionControl<S> pos_;
  AttitudeControl<S> att_;
  RateControl<S> rate_;
  MultirotorMixer<S, N> mixer_;
  LowPass2p<S, 3> gyro_lpf_, dgyro_lpf_;
  BlockDerivative<S, 3> vel_deriv_;
  Vec3<S> gyro_prev_{Vec3<S>::Zero()};
  CascadeStatus<S, N> st_;
  S since_att_{S(0)}, since_pos_{S(0)};
  bool first_{true};
  bool position_resume_{false};  // the position loop was skipped: resume without a kick
  bool imu_resume_{false};       // the gyro filters missed samples: no derivative across the gap
};

}  // namespace pregme::px4
