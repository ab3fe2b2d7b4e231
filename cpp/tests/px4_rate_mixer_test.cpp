// PX4 v1.13 rate PID, attitude P and quad-X mixer against reference/px4-v1.13-cascade.md §2–4.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pregme/px4/attitude_control.hpp"
#include "pregme/px4/mixer.hpp"
#include "pregme/px4/rate_control.hpp"

namespace px4 = pregme::px4;
using V3 = pregme::Vec3<double>;
using V4 = pregme::Vec4<double>;
using B3 = Eigen::Matrix<bool, 3, 1>;

namespace {
constexpr double kTol = 1e-9;
constexpr double kDt = 1.0 / 800.0;
double deg(double d) { return d * M_PI / 180.0; }
/// Least-squares projection of motor values onto one mixer column (the effective command).
double effective(const V4& o, const V4& col) { return o.dot(col) / col.squaredNorm(); }
V4 quatAxisAngle(const V3& axis, double angle) {
  const V3 a = axis.normalized() * std::sin(angle / 2);
  return V4(std::cos(angle / 2), a(0), a(1), a(2));
}
}  // namespace

// --- rate PID ------------------------------------------------------------------------------

TEST(Px4RateControl, OutputIsPOnTheErrorMinusDOnTheMeasuredAcceleration) {
  px4::RateControl<double> rc;
  const V3 u = rc.update(V3(0.1, 0, 0), V3(0.3, 0, 0), V3(2.0, 0, 0), kDt, true);
  EXPECT_NEAR(u(0), 0.15 * 0.2 - 0.003 * 2.0, kTol);
}

TEST(Px4RateControl, IntegratorFreezesInTheSaturatedDirectionOnly) {
  px4::RateControl<double> rc;
  rc.setSaturation(B3(true, false, false), B3(false, true, false));
  rc.update(V3::Zero(), V3(0.5, 0.5, 0.5), V3::Zero(), kDt, false);  // positive errors
  EXPECT_EQ(rc.integral()(0), 0.0);  // roll saturated positive: frozen
  EXPECT_GT(rc.integral()(1), 0.0);  // pitch saturated negative: a positive error still integrates
  EXPECT_GT(rc.integral()(2), 0.0);
  rc.update(V3::Zero(), V3(-0.5, -0.5, 0), V3::Zero(), kDt, false);  // negative errors
  EXPECT_LT(rc.integral()(0), 0.0);  // unwinding out of positive saturation is allowed
  EXPECT_NEAR(rc.integral()(1), 0.2 * 0.5 * kDt * (1 - std::pow(0.5 / deg(400), 2)), kTol);  // frozen
}

TEST(Px4RateControl, IntegratorGainFallsWithTheSquareOfTheErrorAndVanishesAt400DegPerS) {
  px4::RateControl<double> rc;
  rc.update(V3::Zero(), V3(deg(200), deg(400), deg(500)), V3::Zero(), kDt, false);
  EXPECT_NEAR(rc.integral()(0), 0.2 * 0.75 * deg(200) * kDt, kTol);
  EXPECT_EQ(rc.integral()(1), 0.0);
  EXPECT_EQ(rc.integral()(2), 0.0);
}

TEST(Px4RateControl, IntegratorIsClampedToTheLimitAndIdleWhenLanded) {
  px4::RateControl<double> rc;
  for (int k = 0; k < 100000; ++k) rc.update(V3::Zero(), V3(1, -1, 1), V3::Zero(), kDt, false);
  EXPECT_NEAR(rc.integral()(0), 0.3, kTol);
  EXPECT_NEAR(rc.integral()(1), -0.3, kTol);
  px4::RateControl<double> landed;
  landed.update(V3::Zero(), V3(1, 1, 1), V3::Zero(), kDt, true);
  EXPECT_EQ(landed.integral().norm(), 0.0);
}

// --- attitude P -----------------------------------------------------------------------------

TEST(Px4AttitudeControl, ZeroErrorGivesZeroRate) {
  px4::AttitudeControl<double> ac;
  const V4 q = quatAxisAngle(V3(1, 2, 3), 0.7);
  EXPECT_NEAR(ac.update(q, q, 0.0).norm(), 0.0, 1e-12);
}

TEST(Px4AttitudeControl, RollErrorGivesTheRollGainTimesTwoSinHalfAngle) {
  px4::AttitudeControl<double> ac;
  const V3 r = ac.update(V4(1, 0, 0, 0), quatAxisAngle(V3(1, 0, 0), 0.1), 0.0);
  EXPECT_NEAR(r(0), 6.5 * 2 * std::sin(0.05), 1e-12);
  EXPECT_NEAR(r(1), 0.0, 1e-12);
  EXPECT_NEAR(r(2), 0.0, 1e-12);
}

TEST(Px4AttitudeControl, YawWeightTakesThatFractionOfTheYawErrorWithTheGainRestored) {
  px4::AttitudeControl<double> ac;  // MC_YAW_P 2.8, weight 0.4
  const double yaw_err = 0.5;
  const V3 r = ac.update(V4(1, 0, 0, 0), quatAxisAngle(V3(0, 0, 1), yaw_err), 0.0);
  EXPECT_NEAR(r(2), (2.8 / 0.4) * 2 * std::sin(0.4 * yaw_err / 2), 1e-12);
}

TEST(Px4AttitudeControl, TiltIsCorrectedFullyWhileYawIsWeighted) {
  px4::AttitudeControl<double> ac;
  // Setpoint: yawed by 1 rad and rolled by 0.2 rad. The thrust-axis part is corrected at full
  // weight: the roll/pitch rate demand equals that of the pure tilt error, rotated by nothing.
  const V4 qd = pregme::quatMultiply(quatAxisAngle(V3(0, 0, 1), 1.0), quatAxisAngle(V3(1, 0, 0), 0.2));
  const V3 r = ac.update(V4(1, 0, 0, 0), qd, 0.0);
  const V4 q_tilt_only = quatAxisAngle(pregme::Vec3<double>(std::cos(1.0), std::sin(1.0), 0), 0.2);
  const V3 r_tilt = ac.update(V4(1, 0, 0, 0), q_tilt_only, 0.0);
  EXPECT_GT(r.head<2>().norm(), 0.9 * r_tilt.head<2>().norm());
  EXPECT_GT(r(2), 0.0);
}

TEST(Px4AttitudeControl, RatesAreLimited) {
  px4::AttitudeControl<double> ac;
  const V3 r = ac.update(V4(1, 0, 0, 0), quatAxisAngle(V3(1, 1, 0), 1.5), 0.0);
  EXPECT_NEAR(r(0), deg(220), 1e-12);
  EXPECT_NEAR(r(1), deg(220), 1e-12);
}

TEST(Px4AttitudeControl, YawSpeedFeedForwardIsAboutTheWorldZAxis) {
  px4::AttitudeControl<double> ac;
  const V4 q = quatAxisAngle(V3(1, 0, 0), 0.3);  // rolled
  const V3 r = ac.update(q, q, 0.5);
  EXPECT_NEAR(r(0), 0.0, 1e-12);
  EXPECT_NEAR(r(1), 0.5 * std::sin(0.3), 1e-12);  // world z seen from the rolled body
  EXPECT_NEAR(r(2), 0.5 * std::cos(0.3), 1e-12);
}

// --- mixer -----------------------------------------------------------------------------------

TEST(Px4Mixer, HoverGivesEqualMotors) {
  px4::QuadXMixer<double> m;
  const V4 o = m.mix(0, 0, 0, 0.5);
  EXPECT_NEAR((o - V4::Constant(0.5)).norm(), 0.0, kTol);
}

TEST(Px4Mixer, SmallCommandsMixLinearlyWithTheQuadXScales) {
  px4::QuadXMixer<double> m;
  const V4 o = m.mix(0.1, -0.05, 0.02, 0.5);
  const auto& s = m.scales();
  const V4 expected = V4::Constant(0.5) + 0.1 * s.roll - 0.05 * s.pitch + 0.02 * s.yaw;
  EXPECT_NEAR((o - expected).norm(), 0.0, kTol);
  // Signs: positive roll raises the left motors (2 rear-left, 3 front-left).
  EXPECT_GT(s.roll(1), 0.0);
  EXPECT_GT(s.roll(2), 0.0);
  // Positive pitch (nose up) raises the front motors (1, 3); positive yaw the CCW ones (1, 2).
  EXPECT_GT(s.pitch(0), 0.0);
  EXPECT_GT(s.pitch(2), 0.0);
  EXPECT_GT(s.yaw(0), 0.0);
  EXPECT_GT(s.yaw(1), 0.0);
}

TEST(Px4Mixer, OutputsNeverLeaveZeroToOne) {
  px4::QuadXMixer<double> m;
  std::mt19937 gen(12345);  // this test's own generator
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int k = 0; k < 20000; ++k) {
    const V4 o = m.mix(u(gen), u(gen), u(gen), 0.5 * (u(gen) + 0.5));
    for (int i = 0; i < 4; ++i) {
      ASSERT_GE(o(i), 0.0);
      ASSERT_LE(o(i), 1.0);
    }
    // The desaturation itself already keeps the motors in range whenever the roll/pitch demand
    // fits the band (the final clamp only acts on two-sided roll/pitch saturation).
    const V4& pre = m.preClamp();
    EXPECT_LE(pre.maxCoeff(), 1.0 + 1e-9 + std::max(0.0, pre.maxCoeff() - pre.minCoeff() - 1.0));
  }
}

TEST(Px4Mixer, ThrustIsNeverRaisedToMakeRoomForRollWithoutAirmode) {
  px4::QuadXMixer<double> m;
  const double t = 0.1, roll = 0.5;  // would need motors below 0
  const V4 o = m.mix(roll, 0, 0, t);
  EXPECT_NEAR(o.mean(), t, kTol);                    // collective unchanged
  EXPECT_NEAR(o.minCoeff(), 0.0, kTol);              // roll reduced until the motor touches 0
  EXPECT_NEAR(effective(o, m.scales().roll), t / 0.707107, 1e-6);
}

TEST(Px4Mixer, ThrustIsReducedWhenAMotorWouldExceedOne) {
  px4::QuadXMixer<double> m;
  const V4 o = m.mix(0.2, 0, 0, 0.95);
  EXPECT_NEAR(o.maxCoeff(), 1.0, kTol);
  EXPECT_LT(o.mean(), 0.95);
  EXPECT_NEAR(effective(o, m.scales().roll), 0.2, 1e-9);  // roll kept whole
}

TEST(Px4Mixer, YawIsGivenUpBeforeRollAndPitch) {
  px4::QuadXMixer<double> m;
  const V4 o = m.mix(0.5, 0.0, 0.5, 0.5);
  const auto& s = m.scales();
  EXPECT_NEAR(effective(o, s.roll), 0.5, 1e-5);     // roll intact
  EXPECT_LT(effective(o, s.yaw), 0.5 - 0.1);        // yaw reduced
  EXPECT_GT(effective(o, s.yaw), 0.0);              // but not reversed
  EXPECT_NEAR(o.mean(), 0.5, 1e-6);                 // thrust intact
}

TEST(Px4Mixer, RollIsGivenUpBeforePitch) {
  px4::QuadXMixer<double> m;
  // Roll and pitch together need more than the band at t = 0.5; roll is desaturated first,
  // then pitch only if still needed, so pitch keeps more of its demand than roll.
  const V4 o = m.mix(0.6, 0.6, 0.0, 0.5);
  const auto& s = m.scales();
  const double roll_kept = effective(o, s.roll) / 0.6;
  const double pitch_kept = effective(o, s.pitch) / 0.6;
  EXPECT_LT(roll_kept, pitch_kept);
  EXPECT_NEAR(pitch_kept, 1.0, 1e-6);
}

TEST(Px4Mixer, LowClippingFlagsTheAxesThatWouldPushTheMotorLower) {
  px4::QuadXMixer<double> m;
  m.mix(0.5, 0, 0, 0.1);  // motors 1 and 4 (right side) end at 0
  const auto& f = m.saturation();
  EXPECT_TRUE(f.roll_pos);   // more positive roll would lower the right motors further
  EXPECT_FALSE(f.roll_neg);
  EXPECT_TRUE(f.thrust_neg);
  EXPECT_TRUE(f.pitch_pos);  // motor 4 (pitch scale −) and motor 1 (pitch scale +) both clipped
  EXPECT_TRUE(f.pitch_neg);
}

TEST(Px4Mixer, HighClippingIsNotFlaggedWithoutTheSlewLimiter) {
  px4::QuadXMixer<double> m;
  m.mix(0.2, 0, 0, 0.95);
  const auto& f = m.saturation();
  EXPECT_FALSE(f.roll_pos || f.roll_neg || f.pitch_pos || f.pitch_neg || f.yaw_pos || f.yaw_neg);
  EXPECT_TRUE(f.motor_pos);  // the desaturation saw a motor above 1
}

TEST(Px4Mixer, NonFiniteInputsGiveFiniteOutputs) {
  px4::QuadXMixer<double> m;
  const V4 o = m.mix(std::nan(""), 0.1, INFINITY, 0.5);
  EXPECT_TRUE(o.allFinite());
}
