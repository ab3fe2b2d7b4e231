// INDI (pregme/indi.hpp) and its filters (pregme/px4/filters.hpp): the Butterworth design, the
// effectiveness matrix, and closed-loop properties on an ideal rigid body with first-order motors:
// disturbance rejection without an integrator, and filter delay kept out of the reference path.
#include <cmath>

#include <gtest/gtest.h>

#include "pregme/indi.hpp"
#include "pregme/math.hpp"

using S = double;
using V3 = pregme::Vec3<S>;
using V4 = pregme::Vec4<S>;
using M3 = pregme::Mat3<S>;

namespace {
constexpr S kMass = 7.929;
constexpr S kG = 9.81;
constexpr S kTau = 0.05;
constexpr S kPhysicsDt = 0.001;
constexpr int kControlDiv = 2;  // controller at 500 Hz
const S kArm = 0.45 / std::sqrt(2.0);

pregme::IndiParams<S> params() {
  pregme::IndiParams<S> p;
  p.mass = kMass;
  p.inertia = V3(0.192, 0.189, 0.305).asDiagonal();
  p.rotor_pos << kArm, kArm, -0.07, -kArm, -kArm, -0.07, kArm, -kArm, -0.07, -kArm, kArm, -0.07;
  p.rotor_spin = V4(1, 1, -1, -1);
  p.yaw_moment_coeff = 0.025;
  p.thrust_min = 0.0;
  p.thrust_max = 41.3;
  p.motor_time_constant = kTau;
  p.gravity = kG;
  return p;
}

/// Rigid body + first-order motors, NED/FRD, with an external force (world) and torque (body).
struct RigidBody {
  V3 p{0, 0, -1.5}, v{V3::Zero()}, w{V3::Zero()};
  M3 R{M3::Identity()};
  V4 f{V4::Constant(kMass * kG / 4)};
  V3 force_ext_W{V3::Zero()}, torque_ext_B{V3::Zero()};
  pregme::IndiParams<S> prm = params();
  pregme::Indi<S> model{params()};  // only for its effectiveness matrix
  V3 specific_force_B{0, 0, -kG};

  void step(const V4& cmd, S dt) {
    f += (cmd - f) * (1.0 - std::exp(-dt / kTau));
    const pregme::Vec4<S> wrench = model.effectiveness() * f;
    const V3 torque = wrench.head<3>() + torque_ext_B;
    const V3 force_W = R * V3(0, 0, -wrench(3)) + force_ext_W;
    const M3 J = prm.inertia;
    const V3 w_dot = J.inverse() * (torque - w.cross(J * w));
    const V3 a = force_W / kMass + V3(0, 0, kG);
    specific_force_B = R.transpose() * (force_W / kMass);
    w += w_dot * dt;
    R = R * pregme::rotationFromRotvec<S>(V3(w * dt));
    v += a * dt;
    p += v * dt;
  }
  pregme::IndiInput<S> measure(const V3& pos_sp, S yaw_sp) const {
    pregme::IndiInput<S> in;
    in.pos = p; in.vel = v; in.q = pregme::quatFromRotation<S>(R); in.gyro = w; in.accel = specific_force_B;
    in.pos_sp = pos_sp; in.yaw_sp = yaw_sp;
    return in;
  }
};

/// Fly for `seconds`, returning the largest |roll| seen after `from_s`; sets the body's final state.
S fly(RigidBody& body, pregme::Indi<S>& c, const V3& pos_sp, S seconds, S from_s = 0.0) {
  const int n = static_cast<int>(seconds / kPhysicsDt);
  V4 cmd = body.f;
  S max_roll = 0;
  for (int k = 0; k < n; ++k) {
    if (k % kControlDiv == 0) cmd = c.update(body.measure(pos_sp, 0.0), kPhysicsDt * kControlDiv).rotor_thrust;
    body.step(cmd, kPhysicsDt);
    if (k * kPhysicsDt >= from_s) max_roll = std::max(max_roll, std::abs(std::atan2(body.R(2, 1), body.R(2, 2))));
  }
  return max_roll;
}
}  // namespace

// --- filters -------------------------------------------------------------------------------

TEST(LowPass2p, HasUnitDcGainAndMinus3dBAtTheCutoff) {
  const S fs = 500, fc = 10;
  pregme::px4::LowPass2p<S, 1> lp;
  lp.design(fs, fc);
  lp.reset(Eigen::Matrix<S, 1, 1>::Zero());
  for (int k = 0; k < 2000; ++k) lp.apply(Eigen::Matrix<S, 1, 1>::Constant(2.0));
  EXPECT_NEAR(lp.output()(0), 2.0, 1e-9);
  lp.reset(Eigen::Matrix<S, 1, 1>::Zero());
  S peak = 0;
  for (int k = 0; k < 5000; ++k) {
    const S y = lp.apply(Eigen::Matrix<S, 1, 1>::Constant(std::sin(2 * M_PI * fc * k / fs)))(0);
    if (k > 2500) peak = std::max(peak, std::abs(y));
  }
  EXPECT_NEAR(peak, 1 / std::sqrt(2.0), 2e-3);  // pre-warped bilinear: exact at fc
}

TEST(LowPass2p, IsPassThroughAboveNyquist) {
  pregme::px4::LowPass2p<S, 1> lp;
  lp.design(500, 300);
  EXPECT_FALSE(lp.enabled());
  EXPECT_EQ(lp.apply(Eigen::Matrix<S, 1, 1>::Constant(3.0))(0), 3.0);
}

TEST(BlockDerivative, StartsAtZeroAndConvergesToTheSlope) {
  pregme::px4::BlockDerivative<S, 1> d(5.0);
  const S dt = 0.01;
  EXPECT_EQ(d.update(Eigen::Matrix<S, 1, 1>::Constant(1.0), dt)(0), 0.0);
  S y = 0;
  for (int k = 1; k < 300; ++k) y = d.update(Eigen::Matrix<S, 1, 1>::Constant(1.0 + 2.0 * k * dt), dt)(0);
  EXPECT_NEAR(y, 2.0, 1e-9);
}

// --- effectiveness -------------------------------------------------------------------------

TEST(Indi, EffectivenessMapsRotorThrustToTorqueAndCollective) {
  pregme::Indi<S> c(params());
  const auto& B = c.effectiveness();
  // Rotor 1 front-right CCW: roll −y, pitch +x, yaw +κ, collective 1.
  EXPECT_NEAR(B(0, 0), -kArm, 1e-12);
  EXPECT_NEAR(B(1, 0), kArm, 1e-12);
  EXPECT_NEAR(B(2, 0), 0.025, 1e-12);
  EXPECT_NEAR(B(3, 0), 1.0, 1e-12);
  const V4 hover = V4::Constant(kMass * kG / 4);
  const V4 w = B * hover;
  EXPECT_NEAR(w.head<3>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(w(3), kMass * kG, 1e-9);
}

// --- closed loop ----------------------------------------------------------------------------

class IndiClosedLoop : public ::testing::Test {
 protected:
  void start(RigidBody& body, pregme::Indi<S>& c) {
    c.reset(body.measure(body.p, 0.0), body.f);
  }
};

TEST_F(IndiClosedLoop, HoversWithZeroIncrement) {
  RigidBody body;
  pregme::Indi<S> c(params());
  start(body, c);
  fly(body, c, body.p, 2.0);
  EXPECT_NEAR((body.p - V3(0, 0, -1.5)).norm(), 0.0, 1e-6);
  EXPECT_NEAR((body.f - V4::Constant(kMass * kG / 4)).norm(), 0.0, 1e-6);
}

TEST_F(IndiClosedLoop, RejectsAConstantTorqueAndForceWithoutAnIntegrator) {
  RigidBody body;
  pregme::Indi<S> c(params());
  start(body, c);
  body.torque_ext_B = V3(1.5, -1.0, 0.3);  // an arm's reaction, N·m
  body.force_ext_W = V3(5.0, -3.0, 4.0);   // N
  const V3 sp(0, 0, -1.5);
  fly(body, c, sp, 15.0);
  // The increments measure and cancel the disturbance: no steady-state error (a plain PD would
  // keep offsets of force/(m K_p K_v) ≈ 26 cm here).
  EXPECT_LT((body.p - sp).norm(), 0.005);
  EXPECT_LT(std::abs(std::atan2(body.R(2, 1), body.R(2, 2))), 0.06);  // tilted only to hold the force
  EXPECT_LT(body.w.norm(), 1e-3);
}

TEST_F(IndiClosedLoop, FilterDelayStaysOutOfTheReferenceResponse) {
  // With the actuator model exact and all fed-back signals through the same H, the reference
  // response is (nearly) independent of the cutoff (reference A10): compare 4 Hz and 20 Hz.
  auto response = [](S cutoff) {
    auto p = params();
    p.filter_cutoff_hz = cutoff;
    RigidBody body;
    pregme::Indi<S> c(p);
    c.reset(body.measure(body.p, 0.0), body.f);
    std::vector<S> y;
    const V3 sp(1.0, 0, -1.5);  // a 1 m step north
    V4 cmd = body.f;
    for (int k = 0; k < 4000; ++k) {
      if (k % kControlDiv == 0) cmd = c.update(body.measure(sp, 0.0), kPhysicsDt * kControlDiv).rotor_thrust;
      body.step(cmd, kPhysicsDt);
      y.push_back(body.p(0));
    }
    return y;
  };
  const auto slow = response(4.0), fast = response(20.0);
  S max_diff = 0;
  for (size_t k = 0; k < slow.size(); ++k) max_diff = std::max(max_diff, std::abs(slow[k] - fast[k]));
  EXPECT_GT(fast.back(), 0.8);       // the step was taken
  EXPECT_LT(max_diff, 1e-3);         // < 0.1 % of the step (measured 2e-5 m); H's delay differs by 45 ms
}

TEST_F(IndiClosedLoop, AWrongInertiaIsToleratedOnTheSafeSide) {
  // INDI only needs the effectiveness: over-estimating J by 2x (G/Ĝ = 0.5) still converges.
  auto p = params();
  p.inertia *= 2.0;
  RigidBody body;
  pregme::Indi<S> c(p);
  start(body, c);
  body.torque_ext_B = V3(1.0, 0.5, 0.0);
  const V3 sp(0.5, 0.0, -1.5);
  fly(body, c, sp, 12.0);
  EXPECT_LT((body.p - sp).norm(), 0.01);
}

TEST_F(IndiClosedLoop, NonFiniteInputHoldsTheCommand) {
  RigidBody body;
  pregme::Indi<S> c(params());
  start(body, c);
  auto in = body.measure(body.p, 0.0);
  const V4 before = c.update(in, 0.002).rotor_thrust;
  in.gyro(1) = std::nan("");
  const auto& st = c.update(in, 0.002);
  EXPECT_TRUE(st.input_invalid);
  EXPECT_TRUE(st.rotor_thrust.allFinite());
  EXPECT_EQ((st.rotor_thrust - before).norm(), 0.0);
}

TEST(Indi, BuildsAndRunsInSinglePrecision) {
  pregme::IndiParams<float> p;
  p.rotor_pos << 0.32f, 0.32f, 0.0f, -0.32f, -0.32f, 0.0f, 0.32f, -0.32f, 0.0f, -0.32f, 0.32f, 0.0f;
  pregme::Indi<float> c(p);
  pregme::IndiInput<float> in;
  in.accel = pregme::Vec3<float>(0.0f, 0.0f, -9.81f);
  c.reset(in, pregme::Vec4<float>::Constant(p.mass * 9.81f / 4.0f));
  in.pos_sp(0) = 1.0f;
  const auto& st = c.update(in, 0.002f);
  EXPECT_TRUE(st.rotor_thrust.allFinite());
  EXPECT_FALSE(st.input_invalid);
}

TEST(Indi, SacrificesYawBeforeRollPitchAndThrustAtTheLimits) {
  auto p = params();
  pregme::Indi<S> c(p);
  RigidBody body;
  c.reset(body.measure(body.p, 0.0), body.f);
  // A large yaw error (1 rad) with the rotors near hover: the yaw increment alone would drive
  // two rotors past their limits (the yaw effectiveness is only κ = 0.025 m per N).
  const auto& st = c.update(body.measure(body.p, 1.0), 0.002);
  EXPECT_LT(st.yaw_scale, 1.0);
  EXPECT_GE(st.yaw_scale, 0.0);
  EXPECT_TRUE(st.saturated);
  for (int i = 0; i < 4; ++i) {
    EXPECT_GE(st.rotor_thrust(i), p.thrust_min);
    EXPECT_LE(st.rotor_thrust(i), p.thrust_max);
  }
  // Roll and pitch untouched (level, no roll/pitch demand) and the collective kept.
  EXPECT_NEAR(st.torque(0), 0.0, 1e-9);
  EXPECT_NEAR(st.torque(1), 0.0, 1e-9);
  EXPECT_NEAR(st.thrust, st.thrust_sp, 1e-6);
  EXPECT_GT(st.torque(2), 0.0);  // yaw still pushed the right way, just less
}

// --- sensor validity (indi.hpp, "Sensor validity") -------------------------------------------

TEST_F(IndiClosedLoop, StalePositionHoldsTheOuterLoopOutputAndIgnoresTheGarbage) {
  RigidBody body;
  pregme::Indi<S> c(params());
  start(body, c);
  body.force_ext_W = V3(3.0, -2.0, 0.0);  // something for the outer loop to hold against
  const V3 sp(0.2, 0.0, -1.5);
  fly(body, c, sp, 3.0);
  const auto before = c.status();
  V4 cmd = body.f;
  int changed = 0;
  for (int k = 0; k < 300; ++k) {  // 0.3 s: invalid for 0.1 s, then valid but too old
    if (k % kControlDiv == 0) {
      auto in = body.measure(sp, 0.0);
      in.pos = V3(std::nan(""), 1e308, 0);
      in.vel = V3(-INFINITY, 0, 0);
      in.position_valid = k >= 100;
      in.position_age = k >= 100 ? 0.15 : 0.0;
      const auto& st = c.update(in, kPhysicsDt * kControlDiv);
      ASSERT_TRUE(st.position_stale);
      ASSERT_FALSE(st.input_invalid);
      ASSERT_TRUE(st.rotor_thrust.allFinite());
      ASSERT_EQ(st.q_sp, before.q_sp);
      ASSERT_EQ(st.thrust_sp, before.thrust_sp);
      changed += (st.rotor_thrust - cmd).norm() > 0.0;  // the inner loop still acts
      cmd = st.rotor_thrust;
    }
    body.step(cmd, kPhysicsDt);
  }
  EXPECT_GT(changed, 100);
  // Back: the outer loop runs on the current state at once, with a continuous command.
  const auto& st = c.update(body.measure(sp, 0.0), kPhysicsDt * kControlDiv);
  EXPECT_FALSE(st.position_stale);
  EXPECT_NE(st.q_sp, before.q_sp);
  EXPECT_LT(std::abs(st.thrust_sp - before.thrust_sp), 0.05 * before.thrust_sp);
  EXPECT_LT((st.rotor_thrust - cmd).cwiseAbs().maxCoeff(), 1.0);  // N, per rotor
}

TEST_F(IndiClosedLoop, InvalidImuHoldsTheCommandAndRestartsTheFiltersWithoutAKick) {
  RigidBody body;
  pregme::Indi<S> c(params());
  start(body, c);
  const V3 sp(0.3, -0.1, -1.5);
  fly(body, c, sp, 0.5);  // moving: the filters hold non-zero signals
  const auto before = c.status();
  ASSERT_GT(before.omega_dot_f.norm(), 1e-3);
  auto in = body.measure(sp, 0.0);
  in.imu_valid = false;
  in.gyro = V3(std::nan(""), 0, 0);
  in.q = V4(INFINITY, 0, 0, 0);
  in.accel = V3(std::nan(""), std::nan(""), 0);
  for (int k = 0; k < 50; ++k) {  // 0.1 s at 500 Hz
    const auto& st = c.update(in, 0.002);
    ASSERT_TRUE(st.imu_invalid);
    ASSERT_FALSE(st.input_invalid);
    ASSERT_EQ(st.rotor_thrust, before.rotor_thrust);
    ASSERT_EQ(st.omega_dot_f, before.omega_dot_f);  // nothing fed
  }
  // The actuator model followed the held command (first order, 0.1 s = 2 τ_m).
  const V4 expected = before.rotor_thrust + (before.u_actuator - before.rotor_thrust) * std::exp(-0.1 / kTau);
  EXPECT_TRUE(c.status().u_actuator.isApprox(expected, 1e-9));
  // Back with a rate 1 rad/s away from the last one: Ω̇_f = 0, not 1/T_s-sized.
  auto back = body.measure(sp, 0.0);
  back.gyro = V3(1.0, -0.5, 0.2);
  const auto& st = c.update(back, 0.002);
  EXPECT_FALSE(st.imu_invalid);
  EXPECT_TRUE(st.omega_dot_f.isZero());
  EXPECT_TRUE(st.u_filtered.isApprox(expected, 1e-9));  // H[u] restarted at the actuator state
  EXPECT_TRUE(st.rotor_thrust.allFinite());
}
