// PX4 v1.13 position-control pieces against the cases of reference/px4-v1.13-cascade.md §1.
#include <cmath>

#include <gtest/gtest.h>

#include "pregme/px4/position_control.hpp"

namespace px4 = pregme::px4;
using V2 = px4::Vec2<double>;
using V3 = pregme::Vec3<double>;

namespace {
constexpr double kTol = 1e-12;
constexpr double kG = px4::kOneG<double>;
constexpr double kHover = 0.5;
constexpr double kDt = 0.01;
const double kNaN = std::nan("");
}  // namespace

// --- constrainXY: every branch -------------------------------------------------------------

TEST(Px4ConstrainXY, ReturnsTheSumWhenItFits) {
  const V2 r = px4::constrainXY<double>(V2(1, 0), V2(0.5, 0.2), 2.0);
  EXPECT_NEAR(r(0), 1.5, kTol);
  EXPECT_NEAR(r(1), 0.2, kTol);
}

TEST(Px4ConstrainXY, ScalesThePPartAloneWhenItAlreadySaturates) {
  const V2 r = px4::constrainXY<double>(V2(3, 4), V2(0, 1), 2.0);  // ‖v0‖ = 5 >= 2
  EXPECT_NEAR(r(0), 1.2, kTol);
  EXPECT_NEAR(r(1), 1.6, kTol);
}

TEST(Px4ConstrainXY, UsesThePDirectionWhenTheFeedForwardEqualsIt) {
  const V2 r = px4::constrainXY<double>(V2(1.5, 0), V2(1.5004, 0), 2.0);  // ‖v1 − v0‖ < 0.001
  EXPECT_NEAR(r(0), 2.0, kTol);
  EXPECT_NEAR(r(1), 0.0, kTol);
}

TEST(Px4ConstrainXY, UsesTheFeedForwardDirectionWithoutAPPart) {
  const V2 r = px4::constrainXY<double>(V2(0.0005, 0), V2(0, 3), 2.0);  // ‖v0‖ < 0.001
  EXPECT_NEAR(r(0), 0.0, kTol);
  EXPECT_NEAR(r(1), 2.0, kTol);
}

TEST(Px4ConstrainXY, KeepsThePPartAndAddsFeedForwardUpToTheLimit) {
  const V2 v0(1, 0), v1(0, 3);
  const V2 r = px4::constrainXY<double>(v0, v1, 2.0);
  EXPECT_NEAR(r.norm(), 2.0, kTol);      // on the circle
  EXPECT_NEAR(r(0), 1.0, kTol);          // P part kept whole
  EXPECT_NEAR(r(1), std::sqrt(3.0), kTol);  // feed-forward along its own direction
}

// --- tilt limit ---------------------------------------------------------------------------

TEST(Px4LimitTilt, CapsTheAngleAndKeepsTheAzimuth) {
  const double a = 60.0 * M_PI / 180.0, az = 0.7;
  V3 b(std::sin(a) * std::cos(az), std::sin(a) * std::sin(az), std::cos(a));
  px4::limitTilt<double>(b, V3(0, 0, 1), M_PI / 4);
  EXPECT_NEAR(std::acos(b(2)), M_PI / 4, 1e-12);
  EXPECT_NEAR(std::atan2(b(1), b(0)), az, 1e-12);
  EXPECT_NEAR(b.norm(), 1.0, 1e-12);
}

TEST(Px4LimitTilt, LeavesASmallTiltUnchanged) {
  const double a = 0.3;
  const V3 b0(std::sin(a), 0, std::cos(a));
  V3 b = b0;
  px4::limitTilt<double>(b, V3(0, 0, 1), M_PI / 4);
  EXPECT_NEAR((b - b0).norm(), 0.0, 1e-12);
}

TEST(Px4LimitTilt, TiltsTowardsXWhenTheVectorsAreAntiparallel) {
  V3 b(0, 0, -1);
  px4::limitTilt<double>(b, V3(0, 0, 1), M_PI / 4);
  EXPECT_NEAR(b(0), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(b(1), 0.0, 1e-12);
  EXPECT_NEAR(b(2), std::sqrt(0.5), 1e-12);
}

// --- acceleration -> thrust ------------------------------------------------------------------

class Px4Thrust : public ::testing::Test {
 protected:
  px4::PositionControlParams<double> params() const {
    px4::PositionControlParams<double> p;
    p.hover_thrust = kHover;
    return p;
  }
};

TEST_F(Px4Thrust, HoverAccelerationGivesTheHoverThrustStraightUp) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.accelerationToThrust(V3::Zero());
  EXPECT_NEAR((t - V3(0, 0, -kHover)).norm(), 0.0, kTol);
}

TEST_F(Px4Thrust, OneGUpwardsDoublesTheThrust) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.accelerationToThrust(V3(0, 0, -kG));
  EXPECT_NEAR(t(2), -2 * kHover, kTol);
}

TEST_F(Px4Thrust, HorizontalAccelerationTiltsTheThrustForwardAndKeepsTheVerticalPart) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.accelerationToThrust(V3(0.5 * kG, 0, 0));  // 26.6° < 45°
  EXPECT_NEAR(t(2), -kHover, kTol);      // vertical part still balances gravity
  EXPECT_NEAR(t(0), 0.5 * kHover, kTol); // thrust points north (positive x)
}

TEST_F(Px4Thrust, TiltIsLimitedToTiltMax) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.accelerationToThrust(V3(3 * kG, 0, 0));
  EXPECT_NEAR(std::atan2(t(0), -t(2)), M_PI / 4, 1e-12);
  EXPECT_NEAR(t(2), -kHover, kTol);
}

TEST_F(Px4Thrust, DownwardAccelerationIsLimitedToTheMinimumThrust) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.accelerationToThrust(V3(0, 0, 2 * kG));
  EXPECT_NEAR(t.norm(), params().thr_min, kTol);
  EXPECT_LT(t(2), 0.0);
}

// --- vertical-first saturation -------------------------------------------------------------

TEST_F(Px4Thrust, VerticalFirstKeepsTheHorizontalMarginThenScalesXY) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.saturateVerticalFirst(V3(0.5, 0, -0.95));
  EXPECT_NEAR(t(2), -0.95, kTol);  // above the margin limit −√(1 − 0.3²) ≈ −0.954
  EXPECT_NEAR(t(0), std::sqrt(1 - 0.95 * 0.95), kTol);
  EXPECT_NEAR(t.norm(), 1.0, kTol);
}

TEST_F(Px4Thrust, VerticalIsCutOnlyToTheMarginWhenXYIsLarge) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.saturateVerticalFirst(V3(0.8, 0, -1.2));
  EXPECT_NEAR(t(2), -std::sqrt(1 - 0.3 * 0.3), kTol);
  EXPECT_NEAR(t(0), 0.3, kTol);
}

TEST_F(Px4Thrust, VerticalGivesUpOnlyTheSmallHorizontalDemand) {
  px4::PositionControl<double> pc(params());
  const V3 t = pc.saturateVerticalFirst(V3(0.1, 0, -1.2));
  EXPECT_NEAR(t(2), -std::sqrt(1 - 0.01), kTol);
  EXPECT_NEAR(t(0), 0.1, kTol);
}

TEST_F(Px4Thrust, UnsaturatedThrustPassesUnchanged) {
  px4::PositionControl<double> pc(params());
  const V3 t0(0.2, -0.1, -0.6);
  EXPECT_NEAR((pc.saturateVerticalFirst(t0) - t0).norm(), 0.0, kTol);
}

// --- anti-windup and integrator ----------------------------------------------------------

TEST_F(Px4Thrust, VerticalIntegratorStopsWhenMaxThrustAndStillTooSlowUp) {
  px4::PositionControl<double> pc(params());
  // Far below the setpoint: v_sp,z = −3 (up), thrust past −T_max, e_z < 0 → not integrated.
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(0, 0, -100), V3(kNaN, kNaN, kNaN),
                        V3(kNaN, kNaN, kNaN), kDt));
  EXPECT_LE(pc.status().thr_sp(2), -0.9);
  EXPECT_EQ(pc.velocityIntegral()(2), 0.0);
}

TEST_F(Px4Thrust, VerticalIntegratorRunsAtMaxThrustWhenTheErrorPointsBack) {
  px4::PositionControl<double> pc(params());
  // Moving up at 1 m/s with the setpoint here: e_z = +1 while a feed-forward saturates the thrust.
  ASSERT_TRUE(pc.update(V3::Zero(), V3(0, 0, -1), V3::Zero(), V3::Zero(), V3(kNaN, kNaN, kNaN),
                        V3(0, 0, -20), kDt));
  EXPECT_NEAR(pc.velocityIntegral()(2), params().vel_i(2) * 1.0 * kDt, kTol);
}

TEST_F(Px4Thrust, VerticalIntegratorStopsAtMinThrustWhenStillTooSlowDown) {
  px4::PositionControl<double> pc(params());
  // Far above the setpoint: v_sp,z = +1 (down), e_z > 0, and a feed-forward pushes T to T_min.
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(0, 0, 100), V3(kNaN, kNaN, kNaN),
                        V3(0, 0, 15), kDt));
  EXPECT_NEAR(pc.status().thr_sp.norm(), params().thr_min, kTol);
  EXPECT_EQ(pc.velocityIntegral()(2), 0.0);
}

TEST_F(Px4Thrust, HorizontalAntiWindupSubtractsTheUnproducedAcceleration) {
  const auto p = params();
  px4::PositionControl<double> pc(p);
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(100, 0, 0), V3(kNaN, kNaN, kNaN),
                        V3(kNaN, kNaN, kNaN), kDt));
  const auto& s = pc.status();
  const double e_raw = s.vel_sp(0);  // velocity at rest
  const double a_prod = s.thr_sp(0) * kG / kHover;
  ASSERT_GT(s.acc_sp(0), a_prod);  // the tilt limit could not deliver the demand
  const double expected = e_raw - (2.0 / p.vel_p(0)) * (s.acc_sp(0) - a_prod);
  EXPECT_NEAR(s.vel_err_integrated(0), expected, 1e-12);
  EXPECT_LT(s.vel_err_integrated(0), e_raw);
  EXPECT_NEAR(pc.velocityIntegral()(0), p.vel_i(0) * expected * kDt, 1e-12);
}

TEST_F(Px4Thrust, HorizontalErrorIntegratesUnchangedWhenUnsaturated) {
  const auto p = params();
  px4::PositionControl<double> pc(p);
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(0.1, -0.2, 0), V3(kNaN, kNaN, kNaN),
                        V3(kNaN, kNaN, kNaN), kDt));
  EXPECT_NEAR(pc.status().vel_err_integrated(0), 0.95 * 0.1, kTol);
  EXPECT_NEAR(pc.status().vel_err_integrated(1), -0.95 * 0.2, kTol);
}

TEST_F(Px4Thrust, VerticalIntegratorIsClampedToG) {
  auto p = params();
  p.hover_thrust = 0.3;  // so that an integrator of −g does not saturate the thrust
  px4::PositionControl<double> pc(p);
  pc.setVelocityIntegral(V3(0, 0, -kG + 1e-3));
  // Sinking slowly with the setpoint here: e_z = −0.1 integrates upwards (negative) past −g.
  ASSERT_TRUE(pc.update(V3::Zero(), V3(0, 0, 0.1), V3::Zero(), V3::Zero(), V3(kNaN, kNaN, kNaN),
                        V3(kNaN, kNaN, kNaN), 0.04));
  ASSERT_GT(pc.status().thr_sp(2), -p.thr_max);
  EXPECT_NEAR(pc.velocityIntegral()(2), -kG, kTol);
}

TEST_F(Px4Thrust, DTermActsOnTheMeasuredVelocityDerivative) {
  const auto p = params();
  px4::PositionControl<double> pc(p);
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3(1, 0, 0), V3::Zero(), V3(kNaN, kNaN, kNaN),
                        V3(kNaN, kNaN, kNaN), kDt));
  EXPECT_NEAR(pc.status().acc_sp(0), -p.vel_d(0), kTol);
}

TEST_F(Px4Thrust, RejectsANaNStateAndKeepsTheIntegrator) {
  px4::PositionControl<double> pc(params());
  EXPECT_FALSE(pc.update(V3(kNaN, 0, 0), V3::Zero(), V3::Zero(), V3::Zero(), V3::Zero(), V3::Zero(), kDt));
  EXPECT_FALSE(pc.update(V3::Zero(), V3(0, kNaN, 0), V3::Zero(), V3::Zero(), V3::Zero(), V3::Zero(), kDt));
  EXPECT_EQ(pc.velocityIntegral().norm(), 0.0);
}

TEST(Px4VelocityLimits, VerticalVelocitySetpointIsClampedUpAndDown) {
  px4::PositionControl<double> pc;
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(0, 0, -10), V3::Zero(), V3::Zero(), kDt));
  EXPECT_NEAR(pc.status().vel_sp(2), -3.0, kTol);
  ASSERT_TRUE(pc.update(V3::Zero(), V3::Zero(), V3::Zero(), V3(0, 0, 10), V3::Zero(), V3::Zero(), kDt));
  EXPECT_NEAR(pc.status().vel_sp(2), 1.0, kTol);
}

// --- bodyzToAttitude ----------------------------------------------------------------------

TEST(Px4BodyzToAttitude, LevelThrustGivesTheYawRotation) {
  const double yaw = 0.8;
  const auto r = px4::bodyzToAttitude<double>(V3(0, 0, 1), yaw);
  EXPECT_NEAR(r(0, 0), std::cos(yaw), kTol);
  EXPECT_NEAR(r(1, 0), std::sin(yaw), kTol);
  EXPECT_NEAR(r(2, 2), 1.0, kTol);
  EXPECT_NEAR((r.transpose() * r - pregme::Mat3<double>::Identity()).norm(), 0.0, 1e-12);
}

TEST(Px4BodyzToAttitude, TiltedThrustKeepsTheBodyZAndAProperRotation) {
  const V3 z = V3(0.3, -0.2, 1).normalized();
  const auto r = px4::bodyzToAttitude<double>(z, -0.4);
  EXPECT_NEAR((r.col(2) - z).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  // x_b = y_C × z_b with y_C = (−sin ψ, cos ψ, 0): x_b ⟂ y_C, and its horizontal part points at ψ.
  EXPECT_NEAR(r.col(0).dot(V3(std::sin(0.4), std::cos(-0.4), 0)), 0.0, 1e-12);
  EXPECT_NEAR(std::atan2(r(1, 0), r(0, 0)), -0.4, 1e-12);
}
