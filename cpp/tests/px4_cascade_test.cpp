// The assembled PX4 v1.13 cascade (pregme/px4/cascade.hpp): its loop scheduling, and its
// closed loop on an ideal rigid body with first-order motors and the linear thrust model
// F_i = T_max·o_i (the Python adapter's): hover, a position step, and a constant disturbance
// torque that the rate integrator must take up.
#include <cmath>
#include <utility>

#include <gtest/gtest.h>

#include "pregme/math.hpp"
#include "pregme/px4/cascade.hpp"

namespace px4 = pregme::px4;
using S = double;
using V3 = pregme::Vec3<S>;
using V4 = pregme::Vec4<S>;
using M3 = pregme::Mat3<S>;

namespace {
constexpr S kMass = 7.929, kG = 9.81, kTmax = 41.3, kKappa = 0.025, kTau = 0.05;
constexpr S kPhysicsDt = 0.001;
constexpr int kRateDiv = 2;   // rate loop at 500 Hz
constexpr int kMocapDiv = 10; // position samples at 100 Hz
const S kArm = 0.45 / std::sqrt(2.0);
const V3 kInertia(0.192, 0.189, 0.305);

px4::CascadeParams<S> params() {
  px4::CascadeParams<S> p;
  p.position.hover_thrust = kMass * kG / (4 * kTmax);
  // Rate gains rescaled to this vehicle: b_ref / b with b = 4·0.707·L_xy·T_max/I (roll, pitch).
  const V3 b(4 * 0.707107 * kArm * kTmax / kInertia(0), 4 * 0.707107 * kArm * kTmax / kInertia(1),
             4 * kKappa * kTmax / kInertia(2));
  const V3 scale = V3(130, 120, 40.3).cwiseQuotient(b);
  p.rate.p = p.rate.p.cwiseProduct(scale);
  p.rate.i = p.rate.i.cwiseProduct(scale);
  p.rate.d = p.rate.d.cwiseProduct(scale);
  p.rate_loop_hz = 500;
  return p;
}

struct Body {
  V3 p{0, 0, -1.5}, v{V3::Zero()}, w{V3::Zero()};
  M3 R{M3::Identity()};
  V4 f{V4::Constant(kMass * kG / 4)};
  V3 torque_ext{V3::Zero()};

  void step(const V4& motors, S dt) {
    f += (kTmax * motors - f) * (1.0 - std::exp(-dt / kTau));
    // Quad X, PX4 order: 1 FR CCW, 2 RL CCW, 3 FL CW, 4 RR CW. Torque r × (0,0,−f) + spin κ f.
    const V4 x(kArm, -kArm, kArm, -kArm), y(kArm, -kArm, -kArm, kArm), spin(1, 1, -1, -1);
    const V3 torque(-y.dot(f), x.dot(f), kKappa * spin.dot(f));
    const M3 J = kInertia.asDiagonal();
    w += J.inverse() * (torque + torque_ext - w.cross(J * w)) * dt;
    R = R * pregme::rotationFromRotvec<S>(V3(w * dt));
    v += (R * V3(0, 0, -f.sum()) / kMass + V3(0, 0, kG)) * dt;
    p += v * dt;
  }
};

/// Fly; returns the largest tilt [rad] seen.
S fly(Body& body, px4::Cascade<S>& c, const V3& sp, S seconds) {
  V4 motors = body.f / kTmax;
  S max_tilt = 0;
  const int n = static_cast<int>(seconds / kPhysicsDt);
  for (int k = 0; k < n; ++k) {
    if (k % kRateDiv == 0) {
      px4::CascadeInput<S> in;
      in.pos = body.p; in.vel = body.v; in.q = pregme::quatFromRotation<S>(body.R); in.gyro = body.w;
      in.position_new = k % kMocapDiv == 0;
      in.pos_sp = sp;
      motors = c.update(in, kPhysicsDt * kRateDiv).motors;
    }
    body.step(motors, kPhysicsDt);
    max_tilt = std::max(max_tilt, std::acos(std::clamp(body.R(2, 2), -1.0, 1.0)));
  }
  return max_tilt;
}
}  // namespace

TEST(Px4Cascade, RunsAttitudeAt250HzAndPositionOnEachNewSample) {
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = V3(0, 0, -1.5);
  c.reset(in);
  int att = 0, pos = 0;
  for (int k = 0; k < 500; ++k) {  // 1 s at 500 Hz
    in.position_new = k % 5 == 0;
    const auto& st = c.update(in, 0.002);
    att += st.attitude_ran;
    pos += st.position_ran;
  }
  EXPECT_EQ(att, 250);
  EXPECT_EQ(pos, 100);
}

TEST(Px4Cascade, PositionLoopRunsOnTheHeldSampleWhenSamplesStop) {
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = V3(0, 0, -1.5);
  c.reset(in);
  in.position_new = false;
  int pos = 0;
  for (int k = 0; k < 500; ++k) pos += c.update(in, 0.002).position_ran;
  EXPECT_GE(pos, 60);   // every 1.5 periods (16 ms at 500 Hz) ≈ 62 per second
  EXPECT_LE(pos, 70);
}

TEST(Px4Cascade, HoversAtTheHoverThrust) {
  Body body;
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = body.p;
  c.reset(in);
  fly(body, c, V3(0, 0, -1.5), 3.0);
  EXPECT_LT((body.p - V3(0, 0, -1.5)).norm(), 1e-3);
  EXPECT_NEAR(c.status().thrust_sp, kMass * kG / (4 * kTmax), 2e-3);
}

TEST(Px4Cascade, TakesAStepWithoutOvershootingMuch) {
  Body body;
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = body.p;
  c.reset(in);
  const V3 sp(0.8, -0.8, -0.7);
  const S tilt = fly(body, c, sp, 8.0);
  EXPECT_LT((body.p - sp).norm(), 0.05);
  EXPECT_LT(tilt, 45.0 * M_PI / 180.0 + 0.05);  // MPC_TILTMAX_AIR (+ attitude-loop lag)
}

TEST(Px4Cascade, RateIntegratorTakesUpAConstantDisturbanceTorque) {
  Body body;
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = body.p;
  c.reset(in);
  body.torque_ext = V3(2.0, -1.5, 0.2);  // N·m, like an arm held off-centre
  fly(body, c, V3(0, 0, -1.5), 10.0);
  // A ±0.004 rad/s, 2 Hz pitch wobble (±0.02°) remains in this noise-free model: it is excited
  // by the disturbance and sustained by a switching element of the cascade (it is absent without
  // disturbance); anything like an instability would be far larger.
  EXPECT_LT(body.w.norm(), 0.01);
  // Level again and on the spot: the integrators (not a steady error) hold the torque.
  EXPECT_LT(std::acos(std::clamp(body.R(2, 2), -1.0, 1.0)), 0.01);
  EXPECT_LT((body.p - V3(0, 0, -1.5)).norm(), 0.02);
  // Normalised torque needed: τ_ext / (torque per unit command); the integrator carries it.
  const S unit_roll = 4 * 0.707107 * kArm * kTmax;
  EXPECT_NEAR(c.status().rate_int(0), -2.0 / unit_roll, 0.01);
}

TEST(Px4Cascade, BuildsAndRunsInSinglePrecision) {
  // The embedded scalar: same structure, float arithmetic (-Wdouble-promotion guards promotions).
  px4::CascadeParams<float> p;
  p.rate_loop_hz = 500.0f;
  px4::Cascade<float> c(p);
  px4::CascadeInput<float> in;
  in.pos = in.pos_sp = pregme::Vec3<float>(0.0f, 0.0f, -1.5f);
  c.reset(in);
  in.pos_sp(0) = 1.0f;
  pregme::Vec4<float> m = pregme::Vec4<float>::Zero();
  for (int k = 0; k < 100; ++k) m = c.update(in, 0.002f).motors;
  EXPECT_TRUE(m.allFinite());
  EXPECT_GT(c.status().rate_sp.norm(), 0.0f);  // tilting towards the setpoint
}

TEST(Px4Cascade, RateIntegratorFreezesWhileTheMixerClipsAMotorLow) {
  // Far above the setpoint with a downward feed-forward: collective at MPC_THR_MIN (0.12). A
  // rolled attitude asks for a large positive roll rate; the right-hand motors clip at 0, the
  // mixer flags roll_pos, and the roll integrator must not wind up positive through the flag.
  auto run = [](S thrust_case_acc_z, bool expect_frozen) {
    px4::Cascade<S> c(params());
    px4::CascadeInput<S> in;
    in.pos = in.pos_sp = V3(0, 0, -1.5);
    c.reset(in);
    in.acc_sp = V3(0, 0, thrust_case_acc_z);
    const S roll = -0.3;  // rolled left: the controller wants positive roll rate
    in.q = V4(std::cos(roll / 2), std::sin(roll / 2), 0, 0);
    bool flagged = false;
    S after_first = 0;
    for (int k = 0; k < 200; ++k) {
      in.position_new = k % 5 == 0;
      const auto& st = c.update(in, 0.002);
      flagged = flagged || st.saturation.roll_pos;
      if (k == 0) after_first = st.rate_int(0);  // the first tick has no previous mix, no flags
    }
    EXPECT_EQ(flagged, expect_frozen);
    return std::make_pair(after_first, c.status().rate_int(0));
  };
  const auto frozen = run(20.0, true);  // T → T_min: clipping
  const auto free = run(0.0, false);    // hover thrust: no clipping, the error integrates
  EXPECT_GT(frozen.first, 0.0);
  EXPECT_NEAR(frozen.second, frozen.first, 1e-12);  // held from the second tick on
  EXPECT_GT(free.second, 50 * free.first);
}

// ---- Sensor validity (cascade.hpp, "Sensor validity") ----------------------------------------

namespace {
/// A cascade after 0.5 s with a position and velocity error (the velocity integrator is non-zero).
px4::Cascade<S> warmCascade(px4::CascadeInput<S>& in) {
  px4::Cascade<S> c(params());
  in.pos = V3(0, 0, -1.5);
  in.pos_sp = V3(0.3, -0.2, -1.6);
  c.reset(in);
  in.vel = V3(0.05, 0.02, -0.01);
  for (int k = 0; k < 250; ++k) {
    in.position_new = k % 5 == 0;
    c.update(in, 0.002);
  }
  return c;
}
}  // namespace

TEST(Px4Cascade, StalePositionFreezesTheIntegratorAndHoldsTheThrustAndAttitudeSetpoint) {
  px4::CascadeInput<S> in;
  px4::Cascade<S> c = warmCascade(in);
  const auto before = c.status();
  ASSERT_GT(before.vel_int.norm(), 1e-3);
  // 0.3 s of dropout: garbage position, samples flagged invalid (first 0.1 s) or too old (rest).
  px4::CascadeInput<S> bad = in;
  bad.pos = V3(std::nan(""), 1e308, -INFINITY);
  bad.vel = V3(std::nan(""), 0, 0);
  for (int k = 0; k < 150; ++k) {
    bad.position_new = k % 5 == 0;
    bad.position_valid = k >= 50;
    bad.position_age = k >= 50 ? 0.1 + 0.002 * k : 0.0;
    const auto& st = c.update(bad, 0.002);
    ASSERT_TRUE(st.position_stale) << k;
    ASSERT_FALSE(st.position_ran || st.position_invalid) << k;
    ASSERT_TRUE(st.motors.allFinite()) << k;
    EXPECT_TRUE(st.attitude_ran || k % 2 == 1 || k == 0);  // the attitude loop goes on (250 Hz)
  }
  EXPECT_EQ(c.status().vel_int, before.vel_int);
  EXPECT_EQ(c.status().thr_sp_W, before.thr_sp_W);
  EXPECT_EQ(c.status().q_sp, before.q_sp);
  EXPECT_EQ(c.status().position_stale_count, 150u);
  // Valid again with a changed velocity: the loop runs at once, one nominal step, no D kick.
  in.vel = V3(0.5, -0.3, 0.2);
  in.position_new = false;  // even without the new-sample flag
  in.position_age = 0.1;    // the bound itself is still valid
  const auto& st = c.update(in, 0.002);
  EXPECT_FALSE(st.position_stale);
  EXPECT_TRUE(st.position_ran);
  const auto& pc = c.position().status();
  const px4::PositionControlParams<S>& pp = params().position;
  // D term 0: acc_sp = vel_p (v_sp − v) + the integrator before this step.
  const V3 acc_no_d = pp.vel_p.cwiseProduct(V3(pc.vel_sp - in.vel)) + before.vel_int;
  EXPECT_TRUE(pc.acc_sp.isApprox(acc_no_d, 1e-12)) << pc.acc_sp.transpose() << " vs " << acc_no_d.transpose();
  const V3 step = pp.vel_i.cwiseProduct(pc.vel_err_integrated) * 0.01;  // 1 / pos_rate_hz
  EXPECT_TRUE(st.vel_int.isApprox(V3(before.vel_int + step), 1e-12));
}

TEST(Px4Cascade, WithoutTheValidityFlagsTheHeldSampleWindsTheIntegratorUp) {
  // The counterfactual of the test above: the same outage reported only as "no new sample".
  px4::CascadeInput<S> in;
  px4::Cascade<S> c = warmCascade(in);
  const V3 before = c.status().vel_int;
  in.position_new = false;
  for (int k = 0; k < 150; ++k) c.update(in, 0.002);
  EXPECT_GT((c.status().vel_int - before).norm(), 0.02);
}

TEST(Px4Cascade, InvalidImuHoldsTheMotorsFeedsNoFilterAndResumesWithoutAKick) {
  px4::CascadeInput<S> in;
  px4::Cascade<S> c = warmCascade(in);
  in.gyro = V3(0.2, -0.1, 0.05);
  for (int k = 0; k < 50; ++k) c.update(in, 0.002);
  const auto before = c.status();
  px4::CascadeInput<S> bad = in;
  bad.imu_valid = false;
  bad.q = V4(std::nan(""), 0, 0, 0);
  bad.gyro = V3(INFINITY, std::nan(""), 0);
  for (int k = 0; k < 50; ++k) {  // 0.1 s
    bad.position_new = k % 5 == 0;
    const auto& st = c.update(bad, 0.002);
    ASSERT_TRUE(st.imu_invalid);
    ASSERT_EQ(st.motors, before.motors) << k;
    ASSERT_FALSE(st.position_ran || st.attitude_ran);
  }
  EXPECT_EQ(c.status().rate_int, before.rate_int);
  EXPECT_EQ(c.status().vel_int, before.vel_int);
  EXPECT_EQ(c.status().gyro_filtered, before.gyro_filtered);
  EXPECT_EQ(c.status().imu_invalid_count, 50u);
  // Back with a rate 1.2 rad/s away: the filtered rate moves on from where it was, and the
  // derivative filter gets a 0 sample (a difference across the gap would be ~600 rad/s²).
  in.gyro = V3(-0.8, 0.6, 0.0);
  const auto& st = c.update(in, 0.002);
  EXPECT_FALSE(st.imu_invalid);
  px4::LowPass2p<S, 3> dgyro;
  dgyro.design(500.0, params().dgyro_cutoff_hz);
  dgyro.reset(before.ang_accel);  // ≈ the state before the gap (constant rate: a settled filter)
  EXPECT_LT((st.ang_accel - dgyro.apply(V3::Zero())).norm(), 1e-3);
  EXPECT_LT(st.ang_accel.norm(), 1.0);
  const S step = (st.gyro_filtered - before.gyro_filtered).norm() / (in.gyro - before.gyro_filtered).norm();
  EXPECT_GT(step, 0.0);
  EXPECT_LT(step, 0.5);  // a filtered step, not a jump to the new sample
  EXPECT_TRUE(st.position_ran && st.attitude_ran);
  EXPECT_TRUE(st.motors.allFinite());
}

TEST(Px4Cascade, InvalidImuOnTheFirstCallGivesLevelHoverThrust) {
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = V3(0, 0, -1.5);
  c.reset(in);
  in.imu_valid = false;
  const V4 m = c.update(in, 0.002).motors;
  const S hover = params().position.hover_thrust;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(m(i), hover, 1e-12);
}

TEST(Px4Cascade, HoversThroughAMocapDropoutAndResumesWithoutAJump) {
  // Closed loop: 0.3 s without position in hover, flagged; the command afterwards stays close.
  // A disturbance torque keeps the vehicle moving (the integrators have work to do).
  Body body;
  body.torque_ext = V3(0.8, -0.5, 0.1);
  px4::Cascade<S> c(params());
  px4::CascadeInput<S> in;
  in.pos = in.pos_sp = body.p;
  c.reset(in);
  fly(body, c, V3(0, 0, -1.5), 1.0);
  ASSERT_GT(body.v.norm(), 1e-3);
  const S thrust_before = c.status().thrust_sp;
  const V3 int_before = c.status().vel_int;
  V4 motors = body.f / kTmax;
  const V3 p_held = body.p;
  for (int k = 0; k < 300; ++k) {
    if (k % kRateDiv == 0) {
      px4::CascadeInput<S> x;
      x.pos = p_held; x.vel = body.v; x.q = pregme::quatFromRotation<S>(body.R); x.gyro = body.w;
      x.position_new = false; x.position_valid = false; x.pos_sp = V3(0, 0, -1.5);
      motors = c.update(x, kPhysicsDt * kRateDiv).motors;
      ASSERT_TRUE(c.status().position_stale);
    }
    body.step(motors, kPhysicsDt);
  }
  EXPECT_EQ(c.status().vel_int, int_before);
  fly(body, c, V3(0, 0, -1.5), 0.02);  // two position samples after the dropout
  EXPECT_NEAR(c.status().thrust_sp, thrust_before, 0.01);
  EXPECT_LT((c.status().vel_int - int_before).norm(), 1e-3);
}
