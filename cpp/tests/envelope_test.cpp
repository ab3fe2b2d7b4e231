// Tests of the performance envelope and the preset error trajectory (pregme/envelope.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pregme/envelope.hpp"

namespace {

using pregme::EnvelopeParams;
using pregme::PerformanceEnvelope;
using pregme::PresetTrajectory;
using pregme::Vec3;

template <typename S>
EnvelopeParams<S> paperPosition() {
  EnvelopeParams<S> p;
  p.rho0.setConstant(S(3));
  p.rho_inf.setConstant(S(0.05));
  p.l.setConstant(S(1));
  p.c.setConstant(S(5));
  return p;
}

template <typename S>
class EnvelopeTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(EnvelopeTest, Scalars);

TYPED_TEST(EnvelopeTest, RhoStartsAtRho0AndDecaysToRhoInf) {
  using S = TypeParam;
  PerformanceEnvelope<S> env(paperPosition<S>());
  EXPECT_NEAR(env.rho(S(0))(0), S(3), S(1e-6));
  EXPECT_NEAR(env.rho(S(1))(1), S(2.95) * std::exp(S(-1)) + S(0.05), S(1e-6));
  EXPECT_NEAR(env.rho(S(50))(2), S(0.05), S(1e-6));
}

TYPED_TEST(EnvelopeTest, BetaStartsOnTheErrorAndItsRate) {
  using S = TypeParam;
  PresetTrajectory<S> pre(paperPosition<S>());
  const Vec3<S> xi0(S(0.8), S(-0.8), S(0.3)), xi0_dot(S(0.2), S(0), S(-1));
  pre.restart(xi0, xi0_dot);
  const auto s = pre.sample(S(0));
  EXPECT_TRUE(s.beta.isApprox(xi0));
  EXPECT_LT((s.beta_dot - xi0_dot).cwiseAbs().maxCoeff(), S(1e-6));
  EXPECT_LT(pre.sample(S(60)).beta.cwiseAbs().maxCoeff(), S(1e-20) + S(1e-6));
}

TEST(Envelope, BetaDerivativesMatchCentralDifferences) {
  EnvelopeParams<double> p = paperPosition<double>();
  p.l << 0.7, 1.0, 2.5;
  p.c << 5.0, 0.4, 9.0;
  PresetTrajectory<double> pre(p);
  pre.restart(Vec3<double>(0.8, -1.1, 0.05), Vec3<double>(-0.3, 2.0, 0.0));
  const double h = 1e-5;
  for (double t = 0.01; t < 6.0; t += 0.37) {
    const auto m = pre.sample(t - h), c = pre.sample(t), pl = pre.sample(t + h);
    const Vec3<double> d1 = (pl.beta - m.beta) / (2 * h);
    const Vec3<double> d2 = (pl.beta_dot - m.beta_dot) / (2 * h);
    const Vec3<double> d2b = (pl.beta - 2 * c.beta + m.beta) / (h * h);
    EXPECT_LT((d1 - c.beta_dot).cwiseAbs().maxCoeff(), 1e-8) << t;
    EXPECT_LT((d2 - c.beta_ddot).cwiseAbs().maxCoeff(), 1e-8) << t;
    EXPECT_LT((d2b - c.beta_ddot).cwiseAbs().maxCoeff(), 1e-3) << t;
  }
}

TEST(Envelope, RestartBeginsANewManoeuvreFromTheNewError) {
  PresetTrajectory<double> pre(paperPosition<double>());
  pre.restart(Vec3<double>::Constant(1.0), Vec3<double>::Zero());
  EXPECT_LT(pre.sample(10.0).beta.norm(), 1e-3);
  pre.restart(Vec3<double>::Constant(-0.5), Vec3<double>::Constant(0.1));
  EXPECT_TRUE(pre.sample(0.0).beta.isApprox(Vec3<double>::Constant(-0.5)));
  EXPECT_TRUE(pre.b().isApprox(Vec3<double>::Constant(-0.5 + 0.1)));
}

TEST(Envelope, LemmaBoundHoldsOverRandomParameters) {
  // c > |b|/(ρ0 − |ξ̃(0)| − ε)  ⇒  |β(t)| < ρ(t) − ε on a dense time grid.
  std::mt19937 gen(20240601u);  // this test's own generator
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    EnvelopeParams<double> p;
    p.rho_inf.setConstant(0.01 + 0.5 * U(gen));
    p.rho0.setConstant(p.rho_inf(0) + 0.05 + 3.0 * U(gen));
    p.l.setConstant(0.1 + 3.0 * U(gen));
    const double eps = 0.99 * p.rho_inf(0) * U(gen);
    const double e0 = (p.rho0(0) - eps) * 0.999 * U(gen) * (U(gen) < 0.5 ? -1 : 1);
    const double e0_dot = 4.0 * (U(gen) - 0.5);
    const double b = p.l(0) * e0 + e0_dot;
    const double c_min = std::fabs(b) / (p.rho0(0) - std::fabs(e0) - eps);
    p.c.setConstant(c_min * (1.0 + 1e-3 + 2.0 * U(gen)) + 1e-6);
    PresetTrajectory<double> pre(p);
    PerformanceEnvelope<double> env(p);
    pre.restart(Vec3<double>::Constant(e0), Vec3<double>::Constant(e0_dot));
    for (double t = 0.0; t < 12.0 / p.l(0); t += 0.005 / p.l(0)) {
      ASSERT_LT(std::fabs(pre.sample(t).beta(0)), env.rho(t)(0) - eps)
          << "trial " << trial << " t " << t;
    }
  }
}

TEST(ExpDecay, EqualsOneExponentialPerAxisBitForBit) {
  // Shared exponentials for equal rates, separate ones otherwise: each entry is exp(−k_i t) exactly.
  for (const Vec3<double>& k : {Vec3<double>(1, 1, 1), Vec3<double>(1, 2, 3), Vec3<double>(2, 1, 2),
                                Vec3<double>(1, 3, 3), Vec3<double>(0.5, 0.5, 7)}) {
    for (double t : {0.0, 0.004, 1.3, 40.0}) {
      const Vec3<double> r = pregme::expDecay(k, t);
      for (int i = 0; i < 3; ++i) EXPECT_EQ(r(i), std::exp(-k(i) * t)) << k.transpose() << " t " << t;
    }
  }
}

TEST(DecayClock, MatchesTheExponentialOfTheSummedTimeToRoundoff) {
  // Advanced by a 250 Hz tick (attitude) or the alternating 8/12 ms position interval for 60 s:
  // E = e^{−l t}, F = e^{−c t}, t the exact sum of the k steps (counted, not accumulated: a
  // running sum has rounding errors of its own), relative error <= k·2ε (envelope.hpp).
  const Vec3<double> l(1.0, 1.0, 0.5), c(5.0, 3.0, 5.0);
  for (const bool alternating : {false, true}) {
    pregme::DecayClock<double> clock;
    clock.restart(l, c);
    EXPECT_EQ(clock.E(), Vec3<double>::Ones());
    double t = 0, worst = 0;
    int k = 0, n8 = 0, n12 = 0;
    for (; t < 60.0; ++k) {
      const double dt = alternating ? (k % 2 ? 0.012 : 0.008) : 0.004;
      clock.advance(dt);
      (dt == 0.012 ? n12 : n8) += 1;
      t = alternating ? n8 * 0.008 + n12 * 0.012 : n8 * 0.004;
      for (int i = 0; i < 3; ++i) {
        worst = std::fmax(worst, std::fabs(clock.E()(i) / std::exp(-l(i) * t) - 1));
        if (c(i) * t < 600) worst = std::fmax(worst, std::fabs(clock.F()(i) / std::exp(-c(i) * t) - 1));
      }
    }
    EXPECT_LT(worst, 2.0 * k * 2.2e-16) << alternating;
    EXPECT_GT(worst, 0.0);  // a product, not the exponential: the test sees the difference
  }
  // restart() begins again from 1 with the new rates.
  pregme::DecayClock<double> clock;
  clock.restart(l, c);
  clock.advance(0.5);
  clock.restart(l, Vec3<double>(2, 2, 2));
  clock.advance(0.5);
  EXPECT_NEAR(clock.F()(0), std::exp(-1.0), 1e-16);
  EXPECT_NEAR(clock.E()(2), std::exp(-0.25), 1e-16);
}

TEST(EnvelopeParams, ValidRanges) {
  auto p = paperPosition<double>();
  EXPECT_TRUE(p.valid());
  p.rho0(1) = 0.05;  // not above rho_inf
  EXPECT_FALSE(p.valid());
  p = paperPosition<double>();
  p.c(2) = 0;
  EXPECT_FALSE(p.valid());
  p = paperPosition<double>();
  p.l(0) = std::nan("");
  EXPECT_FALSE(p.valid());
}

}  // namespace
