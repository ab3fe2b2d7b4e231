// Tests of the stale/invalid-measurement handling of the PreGME controller (pregme/controller.hpp,
// MeasurementHealth): observers frozen, last valid estimate held, status flags raised, and
// re-basing the position ESO after an outage.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pregme/controller.hpp"

namespace {

using namespace pregme;
using S = double;

constexpr double kMass = 7.926;          // kg
constexpr double kG = 9.81;              // m/s²
constexpr double kArm = 0.45;            // rotor distance from the centre, m
constexpr double kDt = 1.0 / 250.0;      // attitude tick, s
constexpr double kMaxAge = 0.1;          // s
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

ControllerParams<S> params() {
  ControllerParams<S> p;
  p.mass = kMass;
  p.gravity = kG;
  p.inertia.setZero();
  p.inertia.diagonal() << 0.19, 0.18, 0.29;
  const S a = kArm / std::sqrt(2.0);
  p.rotors.pos_B << a, a, 0, -a, -a, 0, a, -a, 0, -a, a, 0;
  p.rotors.spin << 1, 1, -1, -1;
  p.rotors.yaw_moment_coeff = 0.016;
  p.rotors.thrust_min = 0;
  p.rotors.thrust_max = kMass * kG / 2.0;
  // Fast observers (the tuned preset's), so that a few ticks give a clearly non-zero estimate.
  p.position.alpha.setConstant(1.0);
  p.position.eps.setConstant(0.05);
  p.attitude.alpha.setConstant(1.0);
  p.attitude.eps.setConstant(0.03);
  p.max_position_age = kMaxAge;
  return p;
}

VehicleState<S> hoverState() {
  VehicleState<S> x;
  x.p_W << 0.0, 0.0, -1.5;
  return x;
}

Setpoint<S> hoverSetpoint() {
  Setpoint<S> sp;
  sp.p_W << 0.0, 0.0, -1.5;
  return sp;
}

MeasurementHealth<S> stalePosition() {
  MeasurementHealth<S> h;
  h.position_valid = false;
  return h;
}

// A controller that has run 50 ticks (10 position ticks) on a vehicle whose velocity creeps
// (an unmodelled push), so both estimates are non-zero.
struct Warm {
  PreGMEController<S> c{params()};
  VehicleState<S> x = hoverState();
  Setpoint<S> sp = hoverSetpoint();
  Warm() {
    EXPECT_TRUE(c.reset(x, sp));
    for (int k = 1; k <= 50; ++k) {
      x.v_W << 0.002 * k, -0.001 * k, 0.0005 * k;
      x.omega_B << 0.001 * k, 0.0, -0.0005 * k;
      c.update(x, sp, kDt, k % 5 == 0);
    }
    EXPECT_GT(c.positionEso().estimate().norm(), 1e-3);
    EXPECT_GT(c.attitudeEso().estimate().norm(), 1e-3);
  }
};

TEST(RobustStale, StalePositionFreezesThePositionEsoAndHoldsThrustAndDesiredAttitude) {
  Warm w;
  const Vec3<S> dh_v = w.c.positionEso().estimate();
  const Mat3<S> R_d = w.c.diagnostics().R_d;
  const S T = w.c.diagnostics().thrust_cmd;
  const S t_p = w.c.diagnostics().t_manoeuvre_p;
  VehicleState<S> garbage = w.x;
  garbage.p_W << kNaN, 1e300, -kNaN;  // what a dropped mocap might deliver
  garbage.v_W << 50.0, kNaN, 0.0;
  for (int k = 0; k < 125; ++k) {  // 0.5 s of dropout, position ticks requested every time
    const auto& cmd = w.c.update(garbage, w.sp, kDt, true, stalePosition());
    ASSERT_TRUE(cmd.rotor_thrust.allFinite());
    ASSERT_TRUE(cmd.torque.allFinite());
    EXPECT_TRUE(w.c.status().flags & kPositionStale);
    EXPECT_FALSE(w.c.status().flags & kInvalidInput);
  }
  EXPECT_EQ(w.c.positionEso().estimate(), dh_v);        // frozen, bit for bit
  EXPECT_EQ(w.c.diagnostics().R_d, R_d);                // held
  EXPECT_EQ(w.c.diagnostics().thrust_cmd, T);           // held
  EXPECT_EQ(w.c.diagnostics().t_manoeuvre_p, t_p);      // advanced only at the next valid tick
  EXPECT_EQ(w.c.status().position_stale_count, 125u);
  EXPECT_EQ(w.c.status().invalid_count, 0u);
}

TEST(RobustStale, TheAttitudeLoopKeepsRunningWhileThePositionIsStale) {
  Warm w, ref;
  VehicleState<S> x = w.x;
  x.omega_B += Vec3<S>(0.3, -0.2, 0.1);  // a rate disturbance the attitude loop must answer
  const Vec3<S> dh_w = w.c.attitudeEso().estimate();
  w.c.update(x, w.sp, kDt, false, stalePosition());
  ref.c.update(ref.x, ref.sp, kDt, false, stalePosition());
  EXPECT_NE(w.c.attitudeEso().estimate(), dh_w);  // the attitude ESO still runs
  // and the law opposes the disturbance, axis by axis (the torque requested, before allocation)
  const Vec3<S> d_tau = w.c.diagnostics().torque_cmd - ref.c.diagnostics().torque_cmd;
  EXPECT_LT(d_tau(0), 0.0);
  EXPECT_GT(d_tau(1), 0.0);
  EXPECT_LT(d_tau(2), 0.0);
}

TEST(RobustStale, AfterTheOutageThePositionEsoIsRebasedWithItsEstimateKept) {
  Warm rebased, naive;
  const Vec3<S> dh_v = rebased.c.positionEso().estimate();
  // During 0.5 s without mocap the vehicle drifted: it now moves at 0.4 m/s north.
  for (int k = 0; k < 125; ++k) {
    rebased.c.update(rebased.x, rebased.sp, kDt, false, stalePosition());
    naive.c.update(naive.x, naive.sp, kDt, false);  // as if no one told it (no position ticks)
  }
  VehicleState<S> back = rebased.x;
  back.v_W(0) += 0.4;
  back.p_W(0) += 0.1;
  rebased.c.update(back, rebased.sp, kDt, true);
  naive.c.update(back, naive.sp, kDt, true);
  EXPECT_TRUE(rebased.c.positionEso().estimate().isApprox(dh_v, 1e-12));
  EXPECT_FALSE(rebased.c.status().flags & kPositionStale);
  // The observer that integrated across the gap sees a 0.4 m/s error at once: a jump of Δ̂_v.
  EXPECT_GT((naive.c.positionEso().estimate() - dh_v).norm(), 0.1);
  // The position law used the new measurement at the recovery tick.
  EXPECT_NE(rebased.c.diagnostics().z_p(0), naive.c.diagnostics().z_p(0) + 1.0);  // sanity: finite
  EXPECT_NEAR(rebased.c.diagnostics().z_p(0), naive.c.diagnostics().z_p(0), 1e-12);
  EXPECT_GT(rebased.c.diagnostics().t_manoeuvre_p, 0.7);  // the clock kept running (0.2 s + 0.5 s)
}

TEST(RobustStale, ASampleOlderThanTheMaximumAgeIsStale) {
  struct Case { S age; bool stale; };
  const Case cases[] = {{0.0, false}, {kMaxAge * 0.99, false}, {kMaxAge * 1.01, true},
                        {-1e-3, true}, {kNaN, true}, {std::numeric_limits<S>::infinity(), true}};
  for (const Case& cs : cases) {
    Warm w;
    MeasurementHealth<S> h;
    h.position_age = cs.age;
    w.c.update(w.x, w.sp, kDt, true, h);
    EXPECT_EQ(bool(w.c.status().flags & kPositionStale), cs.stale) << "age " << cs.age;
  }
}

TEST(RobustStale, InvalidAttitudeHoldsTheCommandAndFreezesBothObservers) {
  Warm w;
  const AllocationResult<S> before = w.c.lastCommand();
  const Vec3<S> dh_w = w.c.attitudeEso().estimate(), dh_v = w.c.positionEso().estimate();
  VehicleState<S> bad = w.x;
  bad.q_WB << kNaN, 0, 0, 0;
  bad.omega_B << 1e9, kNaN, 0;
  MeasurementHealth<S> h;
  h.attitude_valid = false;
  for (int k = 0; k < 25; ++k) {
    const auto& cmd = w.c.update(bad, w.sp, kDt, k % 5 == 0, h);
    EXPECT_EQ(cmd.rotor_thrust, before.rotor_thrust);
    EXPECT_TRUE(w.c.status().flags & kAttitudeStale);
    EXPECT_FALSE(w.c.status().flags & kInvalidInput);
  }
  EXPECT_EQ(w.c.attitudeEso().estimate(), dh_w);
  EXPECT_EQ(w.c.positionEso().estimate(), dh_v);
  EXPECT_EQ(w.c.status().attitude_stale_count, 25u);
  // Back to valid data: the loops run again, the flag drops.
  w.c.update(w.x, w.sp, kDt, true);
  EXPECT_EQ(w.c.status().flags & (kAttitudeStale | kPositionStale | kInvalidInput), 0u);
  EXPECT_NE(w.c.attitudeEso().estimate(), dh_w);
  EXPECT_TRUE(w.c.lastCommand().rotor_thrust.allFinite());
}

TEST(RobustStale, NonFiniteDataInAMeasurementCalledValidIsStillInvalidInput) {
  Warm w;
  const AllocationResult<S> before = w.c.lastCommand();
  VehicleState<S> bad = w.x;
  bad.p_W(0) = kNaN;
  w.c.update(bad, w.sp, kDt, true);  // health says fresh
  EXPECT_TRUE(w.c.status().flags & kInvalidInput);
  EXPECT_EQ(w.c.lastCommand().rotor_thrust, before.rotor_thrust);
}

TEST(RobustStale, TheMaximumAgeMustBePositiveAndFinite) {
  for (S bad : {0.0, -0.1, kNaN, std::numeric_limits<S>::infinity()}) {
    ControllerParams<S> p = params();
    p.max_position_age = bad;
    EXPECT_FALSE(p.valid()) << bad;
    PreGMEController<S> c;
    EXPECT_FALSE(c.configure(p));
  }
}

TEST(RobustStale, FloatControllerHandlesStaleDataToo) {
  ControllerParams<float> p;
  p.inertia.setZero();
  p.inertia.diagonal() << 0.19f, 0.18f, 0.29f;
  const float a = float(kArm / std::sqrt(2.0));
  p.rotors.pos_B << a, a, 0, -a, -a, 0, a, -a, 0, -a, a, 0;
  p.rotors.spin << 1, 1, -1, -1;
  p.rotors.yaw_moment_coeff = 0.016f;
  p.rotors.thrust_max = float(kMass * kG / 2.0);
  PreGMEController<float> c(p);
  VehicleState<float> x;
  x.p_W << 0, 0, -1.5f;
  Setpoint<float> sp;
  sp.p_W = x.p_W;
  ASSERT_TRUE(c.reset(x, sp));
  MeasurementHealth<float> h;
  h.position_age = 0.5f;  // default max age 0.1 s
  x.p_W(0) = std::numeric_limits<float>::quiet_NaN();
  const auto& cmd = c.update(x, sp, float(kDt), true, h);
  EXPECT_TRUE(cmd.rotor_thrust.allFinite());
  EXPECT_TRUE(c.status().flags & kPositionStale);
  EXPECT_FALSE(c.status().flags & kInvalidInput);
}

}  // namespace
