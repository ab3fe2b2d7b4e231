// Tests of the variable-gain ESO (pregme/eso.hpp), for float and double.
#include <gtest/gtest.h>

#include <cmath>

#include "pregme/eso.hpp"

namespace {

using pregme::EsoParams;
using pregme::ObserverGain;
using pregme::Vec3;
using pregme::VariableGainEso;

constexpr double kW = 0.5;  // the paper's gain-function shape
constexpr double kD = 5.0;

template <typename S>
EsoParams<S> params(S alpha, S eps, ObserverGain gain = ObserverGain::kVariable) {
  EsoParams<S> p;
  p.alpha.setConstant(alpha);
  p.eps.setConstant(eps);
  p.w = S(kW);
  p.d = S(kD);
  p.gain = gain;
  return p;
}

// Runs the ESO on x' = Δ(t) + u(t), u(t) = cos(t), with x integrated exactly (x = sin t + ∫Δ),
// and the mean of u over each interval as the ESO's input. Returns Δ̂ at each step via a callback.
template <typename S, typename DeltaIntegral, typename Visit>
void runOnSignal(VariableGainEso<S>& eso, double dt, double t_end, DeltaIntegral int_delta, Visit visit) {
  auto x_of = [&](double t) { return std::sin(t) + int_delta(t); };
  eso.reset(Vec3<S>::Constant(S(x_of(0.0))));
  for (double t = dt; t <= t_end + 1e-12; t += dt) {
    const double u_mean = (std::sin(t) - std::sin(t - dt)) / dt;
    eso.update(Vec3<S>::Constant(S(x_of(t))), Vec3<S>::Constant(S(u_mean)), S(dt));
    visit(t, double(eso.estimate()(0)));
  }
}

template <typename S>
class EsoTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(EsoTest, Scalars);

TEST(GainFunction, MatchesThePapersFormulaWhereItCanBeEvaluated) {
  for (double e = -20.0; e <= 20.0; e += 0.37) {
    const double ch = std::exp(e) + std::exp(-e);
    const double paper = ch / (kW * ch + kD) * e;
    EXPECT_NEAR(pregme::gainFunction(e, kW, kD, ObserverGain::kVariable), paper, 1e-12 * (1 + std::fabs(paper)));
  }
}

TYPED_TEST(EsoTest, GainFunctionDoesNotOverflowAtLargeErrors) {
  using S = TypeParam;
  for (S e : {S(1e3), S(-1e3), S(1e6), S(-3e30)}) {
    const S g = pregme::gainFunction(e, S(kW), S(kD), ObserverGain::kVariable);
    ASSERT_TRUE(std::isfinite(g)) << e;
    EXPECT_NEAR(g / e, S(1) / S(kW), S(1e-5)) << "large errors have slope 1/w";
    EXPECT_TRUE(std::isfinite(pregme::gainFunctionSlope(e, S(kW), S(kD), ObserverGain::kVariable)));
  }
}

TEST(GainFunction, SlopeMatchesCentralDifferences) {
  const double h = 1e-6;
  for (double e = -8.0; e <= 8.0; e += 0.25) {
    const double fd = (pregme::gainFunction(e + h, kW, kD, ObserverGain::kVariable) -
                       pregme::gainFunction(e - h, kW, kD, ObserverGain::kVariable)) / (2 * h);
    EXPECT_NEAR(pregme::gainFunctionSlope(e, kW, kD, ObserverGain::kVariable), fd, 1e-7);
  }
  EXPECT_DOUBLE_EQ(pregme::gainFunctionSlope(0.0, kW, kD, ObserverGain::kVariable), 1.0 / (kW + kD / 2));
}

TEST(GainFunction, GainAndSlopeFromOneExponentialMatchTheSeparateFunctions) {
  for (double e = -45.0; e <= 45.0; e += 0.113) {
    for (double d : {0.0, 0.5, kD, 100.0}) {
      const pregme::GainAndSlope<double> gs = pregme::gainAndSlope(e, kW, d);
      const double g = pregme::gainFunction(e, kW, d, ObserverGain::kVariable);
      const double slope = pregme::gainFunctionSlope(e, kW, d, ObserverGain::kVariable);
      EXPECT_NEAR(gs.g, g, 1e-14 * std::fabs(g)) << e << " " << d;
      EXPECT_NEAR(gs.slope, slope, 1e-14 * slope) << e << " " << d;
    }
  }
  const pregme::GainAndSlope<double> big = pregme::gainAndSlope(-1e300, kW, kD);
  EXPECT_EQ(big.g, -1e300 / kW);
  EXPECT_EQ(big.slope, 1 / kW);
}

TEST(GainFunction, CurvatureBoundCoversTheCurvatureOnAFineGrid) {
  // |g''| from second differences of g on a 1e-3 grid (not from the slope the bound uses).
  struct Shape { double w, d; };
  for (const Shape sh : {Shape{kW, kD}, Shape{0.3, 0.5}, Shape{0.1, 10.0}, Shape{2.0, 1.0}, Shape{0.05, 100.0}}) {
    auto g = [&](double e) { return pregme::gainFunction(e, sh.w, sh.d, ObserverGain::kVariable); };
    const double h = 1e-3;
    double worst = 0;
    for (double e = 0; e <= 45.0; e += h) worst = std::fmax(worst, std::fabs(g(e + h) - 2 * g(e) + g(e - h)) / (h * h));
    const double bound = pregme::gainCurvatureBound(sh.w, sh.d, ObserverGain::kVariable);
    EXPECT_GE(bound, worst) << sh.w << " " << sh.d;
    EXPECT_LE(bound, 1.2 * worst + 1e-6) << "a loose bound only costs iterations, but this one is far off";
  }
  const float bound_f = pregme::gainCurvatureBound(float(kW), float(kD), ObserverGain::kVariable);
  EXPECT_NEAR(bound_f, pregme::gainCurvatureBound(kW, kD, ObserverGain::kVariable), 1e-4) << "float evaluates it too";
  EXPECT_EQ(pregme::gainCurvatureBound(kW, kD, ObserverGain::kLinear), 0.0);
  EXPECT_EQ(pregme::gainCurvatureBound(kW, 0.0, ObserverGain::kVariable), 0.0);
}

// Root of e + κ g(e) = r by plain bisection in double (the independent reference).
double bisectRoot(double r, double kappa) {
  double lo = std::fmin(r, 0.0), hi = std::fmax(r, 0.0);
  for (int k = 0; k < 200 && hi - lo > 0; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (mid + kappa * pregme::gainFunction(mid, kW, kD, ObserverGain::kVariable) - r > 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

TYPED_TEST(EsoTest, ImplicitStepMatchesABisectionRootAtEveryStep) {
  // Errors from 1e-9 to 1e3, sign changes, jumps and varying dt: the warm-started Newton solve
  // and its early stop must land on the root that bisection finds, to a few ulp.
  using S = TypeParam;
  const S alpha = S(1), eps = S(0.25);
  VariableGainEso<S> eso(params(alpha, eps));
  eso.reset(Vec3<S>::Zero());
  double worst_e = 0, worst_dh = 0;
  const double ulp = std::numeric_limits<S>::epsilon();
  for (int k = 1; k <= 3000; ++k) {
    const double scale = std::pow(10.0, -9.0 + 12.0 * ((k * 7919) % 1000) / 1000.0);
    const S dt = S(k % 3 == 0 ? 0.01 : 0.004);
    Vec3<S> x, u;
    for (int i = 0; i < 3; ++i) {
      x(i) = S(double(eso.auxState()(i)) + scale * std::sin(0.37 * k + i) * (k % 97 == 0 ? 1e3 / scale : 1.0));
      u(i) = S(3.0 * std::cos(0.11 * k * (i + 1)));
    }
    const Vec3<S> h = eso.auxState();
    ASSERT_TRUE(eso.update(x, u, dt));
    for (int i = 0; i < 3; ++i) {
      const S r = x(i) - (h(i) + dt * u(i));  // as the ESO forms it
      const S kappa = dt * alpha / eps;
      const double root = bisectRoot(double(r), double(kappa));
      const double dh = double(alpha / eps) * pregme::gainFunction(root, kW, kD, ObserverGain::kVariable);
      const double scale_e = std::fmax(std::fabs(root), std::fabs(double(r)));
      worst_e = std::fmax(worst_e, std::fabs(double(eso.error()(i)) - root) / (ulp * scale_e));
      worst_dh = std::fmax(worst_dh, std::fabs(double(eso.estimate()(i)) - dh) / (ulp * std::fabs(dh) + 1e-300));
    }
  }
  EXPECT_LT(worst_e, 8.0) << "root error, ulp of max(|e|, |r|)";
  EXPECT_LT(worst_dh, 16.0) << "estimate error, ulp of |Δ̂|";
}

TYPED_TEST(EsoTest, ResetStartsFromTheMeasurementWithZeroEstimate) {
  using S = TypeParam;
  VariableGainEso<S> eso(params(S(1), S(0.25)));
  const Vec3<S> x(S(1), S(-2), S(3));
  eso.reset(x);
  EXPECT_EQ(eso.auxState(), x);
  EXPECT_EQ(eso.estimate(), Vec3<S>::Zero());
}

TYPED_TEST(EsoTest, ConvergesToAConstantDelta) {
  using S = TypeParam;
  constexpr double kDelta = 2.0;
  VariableGainEso<S> eso(params(S(1), S(0.25)));  // small-error bandwidth 4/3 rad/s
  double last = 0;
  runOnSignal(eso, 0.004, 20.0, [](double t) { return kDelta * t; }, [&](double, double dh) { last = dh; });
  EXPECT_NEAR(last, kDelta, 2e-3 * kDelta);
}

TEST(Eso, ErrorOnASinusoidalDeltaShrinksAsEpsShrinks) {
  // Δ = sin(ωt) with amplitude small enough for the linear regime: the error is then that of a
  // first-order low-pass with rate k = α/(ε(w + d/2)), RMS = |jω/(jω + k)|/√2.
  constexpr double kOmega = 2 * M_PI * 1.0;  // 1 Hz, an arm's swing
  double previous_rms = 1e9;
  for (double eps : {0.5, 0.1, 0.02, 0.004}) {
    VariableGainEso<double> eso(params(1.0, eps));
    double sum = 0;
    int n = 0;
    runOnSignal(eso, 0.001, 12.0, [&](double t) { return (1 - std::cos(kOmega * t)) / kOmega; },
                [&](double t, double dh) {
                  if (t > 8.0) { sum += std::pow(dh - std::sin(kOmega * t), 2); ++n; }
                });
    const double rms = std::sqrt(sum / n);
    const double k = 1.0 / (eps * (kW + kD / 2));
    const double predicted = kOmega / std::sqrt(kOmega * kOmega + k * k) / std::sqrt(2.0);
    EXPECT_LT(rms, previous_rms) << "eps=" << eps;
    EXPECT_NEAR(rms, predicted, 0.06 * predicted) << "eps=" << eps;
    previous_rms = rms;
  }
  EXPECT_LT(previous_rms, 0.06);
}

TEST(Eso, SmallErrorStepResponseShowsTheSmallErrorBandwidth) {
  // A step of Δ so small that g stays linear: Δ̂ is a first-order lag with rate α/(ε(w + d/2)).
  constexpr double kAlpha = 1.0, kEps = 0.25, kStep = 1e-4, kDt = 1e-4;
  VariableGainEso<double> eso(params(kAlpha, kEps));
  const double bandwidth = kAlpha / (kEps * (kW + kD / 2));
  EXPECT_NEAR(eso.smallErrorBandwidth()(0), bandwidth, 1e-12);
  double t63 = -1;
  runOnSignal(eso, kDt, 3.0 / bandwidth, [](double t) { return kStep * t; }, [&](double t, double dh) {
    if (t63 < 0 && dh >= (1 - std::exp(-1.0)) * kStep) t63 = t;
  });
  EXPECT_NEAR(t63, 1.0 / bandwidth, 0.01 / bandwidth);
}

TEST(Eso, LinearGainHasTheVariableGainsLargeErrorBandwidth) {
  constexpr double kAlpha = 1.0, kEps = 0.25, kStep = 1.0, kDt = 1e-4;
  VariableGainEso<double> eso(params(kAlpha, kEps, ObserverGain::kLinear));
  const double bandwidth = kAlpha / (kEps * kW);
  EXPECT_NEAR(eso.smallErrorBandwidth()(0), bandwidth, 1e-12);
  double t63 = -1;
  runOnSignal(eso, kDt, 3.0 / bandwidth, [](double t) { return kStep * t; }, [&](double t, double dh) {
    if (t63 < 0 && dh >= (1 - std::exp(-1.0)) * kStep) t63 = t;
  });
  EXPECT_NEAR(t63, 1.0 / bandwidth, 0.01 / bandwidth);
}

TEST(Eso, LargeStepsConvergeFasterThanTheSmallErrorBandwidthPredicts) {
  // The point of the variable gain: for large errors the gain rises towards 1/w.
  constexpr double kAlpha = 1.0, kEps = 0.25, kStep = 20.0, kDt = 1e-4;
  VariableGainEso<double> eso(params(kAlpha, kEps));
  const double small_bw = kAlpha / (kEps * (kW + kD / 2));
  double t63 = -1;
  runOnSignal(eso, kDt, 3.0 / small_bw, [](double t) { return kStep * t; }, [&](double t, double dh) {
    if (t63 < 0 && dh >= (1 - std::exp(-1.0)) * kStep) t63 = t;
  });
  EXPECT_GT(t63, 0);
  EXPECT_LT(t63, 0.5 / small_bw);
}

TYPED_TEST(EsoTest, StaysStableWhereForwardEulerWouldDiverge) {
  using S = TypeParam;
  // α/ε = 2000 1/s at dt = 4 ms: κ g'(0) = 2.67 > 2, forward Euler's stability limit.
  constexpr double kDelta = 3.0;
  VariableGainEso<S> eso(params(S(1), S(5e-4)));
  double worst_late = 0;
  runOnSignal(eso, 0.004, 2.0, [](double t) { return kDelta * t; }, [&](double t, double dh) {
    ASSERT_TRUE(std::isfinite(dh));
    if (t > 1.0) worst_late = std::fmax(worst_late, std::fabs(dh - kDelta));
  });
  EXPECT_LT(worst_late, 1e-2);
}

TYPED_TEST(EsoTest, RejectsNonFiniteInputAndKeepsItsState) {
  using S = TypeParam;
  VariableGainEso<S> eso(params(S(1), S(0.25)));
  eso.reset(Vec3<S>::Ones());
  ASSERT_TRUE(eso.update(Vec3<S>::Constant(S(1.01)), Vec3<S>::Zero(), S(0.004)));
  const Vec3<S> h = eso.auxState(), dh = eso.estimate();
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  EXPECT_FALSE(eso.update(Vec3<S>(nan, S(0), S(0)), Vec3<S>::Zero(), S(0.004)));
  EXPECT_FALSE(eso.update(Vec3<S>::Ones(), Vec3<S>(S(0), inf, S(0)), S(0.004)));
  EXPECT_FALSE(eso.update(Vec3<S>::Ones(), Vec3<S>::Zero(), S(0)));
  EXPECT_FALSE(eso.update(Vec3<S>::Ones(), Vec3<S>::Zero(), nan));
  EXPECT_EQ(eso.auxState(), h);
  EXPECT_EQ(eso.estimate(), dh);
}

TEST(EsoParams, ValidRanges) {
  EXPECT_TRUE(params(1.0, 0.5).valid());
  EXPECT_FALSE(params(0.0, 0.5).valid());
  EXPECT_FALSE(params(-1.0, 0.5).valid());
  EXPECT_FALSE(params(1.0, 0.0).valid());
  EXPECT_FALSE(params(1.0, 1.0).valid());
  auto p = params(1.0, 0.5);
  p.w = 0;
  EXPECT_FALSE(p.valid());
}

}  // namespace
