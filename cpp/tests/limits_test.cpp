// Tests of pregme/limits.hpp (thrust-vector limit, feasible preset rate) and of the per-manoeuvre
// c and the peak |β''| of pregme/envelope.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pregme/limits.hpp"

namespace {

using namespace pregme;

constexpr double kG = 9.81;
constexpr double kMass = 7.929;
constexpr double kTmax = 4 * 41.3;  // the paper vehicle's Σ f_max, N

double tiltOf(const Vec3<double>& T) { return std::atan2(std::hypot(T(0), T(1)), T(2)); }

TEST(PeakBetaDdot, MatchesADenseSampleOfBetaDdotOverRandomManoeuvres) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(-1, 1), pos(0.2, 8);
  for (int trial = 0; trial < 300; ++trial) {
    EnvelopeParams<double> e;
    e.l.setConstant(pos(gen) / 2);
    e.c.setConstant(pos(gen));
    e.rho0.setConstant(10);
    PresetTrajectory<double> pre(e);
    const Vec3<double> xi0(u(gen), 0, 0), xi0_dot(2 * u(gen), 0, 0);
    pre.restart(xi0, xi0_dot);
    double sampled = 0;
    for (double t = 0; t < 40.0 / e.l(0); t += 1e-3) sampled = std::fmax(sampled, std::fabs(pre.sample(t).beta_ddot(0)));
    const double peak = peakBetaDdot(xi0(0), pre.b()(0), e.l(0), e.c(0));
    EXPECT_GE(peak, sampled - 1e-9) << "trial " << trial;
    EXPECT_NEAR(peak, sampled, 1e-4 * (1 + sampled)) << "trial " << trial;
  }
}

TEST(PeakBetaDdot, ForAStepFromRestIsLTimesCPlusLTimesTheStep) {
  EXPECT_NEAR(peakBetaDdot(0.8, 0.8, 1.0, 5.0), 1.0 * 6.0 * 0.8, 1e-12);
  EXPECT_NEAR(peakBetaDdot(-0.8, -1.6, 2.0, 1.5), 2.0 * 3.5 * 0.8, 1e-12);
}

TEST(PresetTrajectory, WithARateChosenPerManoeuvreItsDerivativesMatchCentralDifferences) {
  EnvelopeParams<double> e;
  e.l << 1.0, 0.7, 1.3;
  e.c.setConstant(5);
  PresetTrajectory<double> pre(e);
  const Vec3<double> c(1.7, 0.4, 3.1);
  pre.restart(Vec3<double>(0.8, -0.5, 0.3), Vec3<double>(0.2, 0.1, -0.4), c);
  EXPECT_TRUE(pre.c().isApprox(c));
  const double h = 1e-5;
  for (double t : {0.05, 0.3, 1.0, 2.5}) {
    const auto m = pre.sample(t - h), s = pre.sample(t), p = pre.sample(t + h);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(s.beta_dot(i), (p.beta(i) - m.beta(i)) / (2 * h), 1e-7);
      EXPECT_NEAR(s.beta_ddot(i), (p.beta_dot(i) - m.beta_dot(i)) / (2 * h), 1e-7);
    }
  }
  // β(0) = ξ̃(0), β'(0) = ξ̃'(0) whatever c is.
  const auto s0 = pre.sample(0);
  EXPECT_NEAR(s0.beta(1), -0.5, 1e-15);
  EXPECT_NEAR(s0.beta_dot(2), -0.4, 1e-15);
}

TEST(LimitThrustVector, InsideTheLimitsItChangesNothing) {
  const Vec3<double> T(10, -5, 80);
  const auto r = limitThrustVector(T, 0.7853981633974483, 5.0, 150.0);
  EXPECT_EQ(r.T_vec, T);
  EXPECT_FALSE(r.tilt_limited);
  EXPECT_FALSE(r.thrust_limited);
}

TEST(LimitThrustVector, TheTiltLimitRaisesTheVerticalPartAndKeepsTheHorizontalDemand) {
  const double tilt = 0.6;
  const Vec3<double> T(60, -80, 50);  // tilt 63°, magnitude room to spare
  const auto r = limitThrustVector(T, tilt, 5.0, 200.0);
  EXPECT_TRUE(r.tilt_limited);
  EXPECT_FALSE(r.thrust_limited);
  EXPECT_NEAR(tiltOf(r.T_vec), tilt, 1e-12);
  EXPECT_NEAR(r.T_vec(2), 100.0 / std::tan(tilt), 1e-9);
  EXPECT_DOUBLE_EQ(r.T_vec(0), 60.0);
  EXPECT_DOUBLE_EQ(r.T_vec(1), -80.0);
}

TEST(LimitThrustVector, WithoutThrustToSpareTheHorizontalPartIsCutAtTheTiltLimit) {
  const double tilt = 0.6;
  const Vec3<double> T(60, -80, 50);
  const auto r = limitThrustVector(T, tilt, 5.0, 120.0);
  EXPECT_TRUE(r.thrust_limited);
  EXPECT_NEAR(r.T_vec.norm(), 120.0, 1e-9);
  EXPECT_LE(tiltOf(r.T_vec), tilt + 1e-12);
  EXPECT_NEAR(r.T_vec(0) / r.T_vec(1), 60.0 / -80.0, 1e-12);  // same heading
}

TEST(LimitThrustVector, TheMagnitudeStaysInsideItsLimitsAndTheMapIsContinuous) {
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-300, 300);
  const double tilt = 0.7, Tmin = 8, Tmax = 140;
  for (int k = 0; k < 2000; ++k) {
    const Vec3<double> T(u(gen), u(gen), u(gen));
    const auto r = limitThrustVector(T, tilt, Tmin, Tmax);
    EXPECT_LE(r.T_vec.norm(), Tmax * (1 + 1e-12));
    EXPECT_GE(r.T_vec.norm(), Tmin * (1 - 1e-12));
    EXPECT_LE(tiltOf(r.T_vec), tilt + 1e-12);
    // Continuous (not Lipschitz: √(T_max² − v²) at v → T_max): a tiny change never jumps.
    const Vec3<double> dT(1e-8, -1e-8, 1e-8);
    EXPECT_LE((limitThrustVector<double>(T + dT, tilt, Tmin, Tmax).T_vec - r.T_vec).norm(), 1e-2);
  }
  // Asking for free fall: the vertical part stays at T_min, no tilt.
  const auto ff = limitThrustVector(Vec3<double>(0, 0, -20), tilt, Tmin, Tmax);
  EXPECT_TRUE(ff.thrust_limited);
  EXPECT_EQ(ff.T_vec, Vec3<double>(0, 0, Tmin));
}

PresetFeasibilityInput<double> paperStep(const Vec3<double>& xi0) {
  PresetFeasibilityInput<double> in;
  in.xi0 = xi0;
  in.envelope.rho0.setConstant(3);
  in.envelope.rho_inf.setConstant(0.05);
  in.envelope.l.setConstant(1);
  in.envelope.c.setConstant(5);
  in.w0 = Vec3<double>(0, 0, kG);
  in.mass = kMass;
  in.T_min = 0.05 * kTmax;
  in.T_max = 0.9 * kTmax;
  in.tilt_max = 0.7853981633974483;
  in.motor_time_constant = 0.05;
  in.check_attitude = true;
  in.attitude_rho0.setConstant(0.4);
  return in;
}

// Every constraint of the rule, checked pointwise along the chosen trajectory.
void expectTrajectoryInsideTheLimits(const PresetFeasibilityInput<double>& in, const PresetRate<double>& rate) {
  PresetTrajectory<double> pre(in.envelope);
  pre.restart(in.xi0, in.xi0_dot, rate.c);
  PerformanceEnvelope<double> env(in.envelope);
  const double k = in.accel_share;
  for (double t = 0; t < 15; t += 2e-3) {
    const auto s = pre.sample(t);
    const Vec3<double> a = in.w0 - s.beta_ddot;  // T_vec/m of the feed-forward
    EXPECT_LE(a.norm(), in.w0.norm() + k * (in.T_max / in.mass - in.w0.norm()) + 1e-9) << t;
    EXPECT_GE(a(2), in.w0(2) - k * (in.w0(2) - in.T_min / in.mass) - 1e-9) << t;
    EXPECT_LE(std::hypot(a(0), a(1)), k * std::tan(in.tilt_max) * a(2) + 1e-9) << t;
    const Vec3<double> rho = env.rho(t);
    for (int i = 0; i < 3; ++i)
      EXPECT_LT(std::fabs(s.beta(i)), rho(i) - in.envelope_margin * in.envelope.rho_inf(i) + 1e-12) << t;
  }
  const Vec3<double> T0 = in.mass * (in.w0 - pre.sample(0).beta_ddot);
  const auto da = desiredAttitude<double>(limitThrustVector(T0, in.tilt_max, in.T_min, in.T_max).T_vec, 0.0,
                                  Mat3<double>(Mat3<double>::Identity()), 1e-3);
  const Vec4<double> q = quatFromRotation(Mat3<double>(da.R_d.transpose() * in.R));
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::fabs(q(1 + i)), in.attitude_share * in.attitude_rho0(i) + 1e-12);
}

TEST(FeasiblePresetRate, ThePapersStepGetsASlowerCAndItsDemandStaysInsideTheLimits) {
  const auto in = paperStep(Vec3<double>(-0.8, 0.8, -0.8));  // the setpoint scenario's step
  const auto rate = feasiblePresetRate(in);
  EXPECT_TRUE(rate.feasible);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(rate.c(i), 5.0);
    EXPECT_GT(rate.c(i), 0.8 / (3 - 0.8 - 0.025));  // the Lemma's bound
    EXPECT_NEAR(rate.peak_accel(i), 1.0 * (rate.c(i) + 1.0) * 0.8, 1e-9);  // from rest: l(c + l)|ξ̃(0)|
  }
  expectTrajectoryInsideTheLimits(in, rate);
  // The rule picks the largest such c: 1 % more breaks a constraint.
  PresetFeasibilityInput<double> more = in;
  more.envelope.c = rate.c * 1.01;
  more.envelope.c = more.envelope.c.cwiseMin(Vec3<double>::Constant(5.0));
  EXPECT_FALSE(feasiblePresetRate(more).c.isApprox(more.envelope.c));
}

TEST(FeasiblePresetRate, ASmallStepKeepsTheConfiguredC) {
  const auto in = paperStep(Vec3<double>(0.05, -0.02, 0.01));
  const auto rate = feasiblePresetRate(in);
  EXPECT_TRUE(rate.feasible);
  EXPECT_TRUE(rate.c.isApprox(Vec3<double>::Constant(5.0)));
}

TEST(FeasiblePresetRate, ASlowMotorCapsC) {
  auto in = paperStep(Vec3<double>(0.05, -0.02, 0.01));
  in.motor_time_constant = 0.1;
  const auto rate = feasiblePresetRate(in);
  EXPECT_NEAR(rate.c.maxCoeff(), 0.25 / 0.1, 1e-12);
}

TEST(FeasiblePresetRate, WhenTheLemmaNeedsMoreThanTheActuatorsGiveTheLemmaWins) {
  auto in = paperStep(Vec3<double>(-2.5, 2.5, 0));
  in.tilt_max = 0.2;  // 11°: no c can fly a 2.5 m step inside a 3 m envelope from rest
  const auto rate = feasiblePresetRate(in);
  EXPECT_FALSE(rate.feasible);
  EXPECT_NEAR(rate.c(0), 2.5 / (3 - 2.5 - 0.025), 1e-12);
}

TEST(FeasiblePresetRate, AConfiguredCBelowTheLemmasBoundIsRaised) {
  auto in = paperStep(Vec3<double>(0.5, 0, 0));
  in.envelope.c.setConstant(0.05);
  const auto rate = feasiblePresetRate(in);
  EXPECT_NEAR(rate.c(0), 0.5 / (3 - 0.5 - 0.025), 1e-12);
}

TEST(FeasiblePresetRate, WithoutTheEnvelopeBoundTheActuatorsAloneChooseC) {
  // envelope_shaping off: the Lemma's lower bound (6) is not applied, so a configured c below it stays.
  auto in = paperStep(Vec3<double>(0.5, 0, 0));
  in.envelope.c.setConstant(0.05);
  in.envelope_bound = false;
  const auto rate = feasiblePresetRate(in);
  EXPECT_TRUE(rate.feasible);
  EXPECT_NEAR(rate.c(0), 0.05, 1e-12);  // not the Lemma's 0.5 / (3 − 0.5 − 0.025) = 0.202
}

}  // namespace
