// Tests of the pregme-flight pieces against the formulas of reference/pregme-public-flight-code.md,
// each recomputed here independently (plain scalar code, not the headers' helpers).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pregme/flight/com.hpp"
#include "pregme/flight/injection.hpp"
#include "pregme/flight/observers.hpp"
#include "pregme/flight/preset.hpp"
#include "pregme/flight/thrust.hpp"

namespace fl = pregme::flight;
using V3 = pregme::Vec3<double>;
using M3 = pregme::Mat3<double>;

namespace {
constexpr double kC1 = 0.3, kC2 = 0.5;

// The reference's G, literally: L ē (e^ē + e^−ē) / (c1 (e^ē + e^−ē) + c2), ē = clamp(e, ±20).
double referenceGain(double e, double L) {
  const double eb = std::fmax(-20.0, std::fmin(20.0, e));
  const double s = std::exp(eb) + std::exp(-eb);
  return L * eb * s / (kC1 * s + kC2);
}
}  // namespace

TEST(FlightGain, EqualsTheReferenceFormulaIncludingTheClamp) {
  for (double e : {-30.0, -20.0, -3.7, -0.2, 0.0, 1e-4, 0.5, 2.0, 19.9, 25.0, 1e6}) {
    EXPECT_NEAR(fl::clampedGain(e, 0.7, kC1, kC2), referenceGain(e, 0.7), 1e-12 * (1 + std::fabs(e)))
        << "e = " << e;
  }
  EXPECT_DOUBLE_EQ(fl::clampedGain(25.0, 1.0, kC1, kC2), fl::clampedGain(20.0, 1.0, kC1, kC2));
}

TEST(FlightGain, SlopesAreTwoLOverTwoC1PlusC2NearZeroAndLOverC1Far) {
  const double L = 0.01, h = 1e-6;
  EXPECT_NEAR(fl::clampedGain(h, L, kC1, kC2) / h, 2 * L / (2 * kC1 + kC2), 1e-9);
  const double far = (fl::clampedGain(15.0, L, kC1, kC2) - fl::clampedGain(14.0, L, kC1, kC2));
  EXPECT_NEAR(far, L / kC1, 1e-6);  // sech(14) terms remain at the 1e-5 relative level
}

TEST(FlightGain, NonFiniteErrorOrGainGivesZero) {
  EXPECT_EQ(fl::clampedGain(std::nan(""), 1.0, kC1, kC2), 0.0);
  EXPECT_EQ(fl::clampedGain(1.0, std::numeric_limits<double>::infinity(), kC1, kC2), 0.0);
}

TEST(CascadeEso, FirstCallLatchesPositionThenStagesUpdateInOrder) {
  fl::CascadeEso<double> eso;
  fl::FlightEsoShape<double> sh;  // c1 0.3, c2 0.5, eps 1
  sh.eps = 0.8;
  const V3 L1(0.4, 0.5, 0.6), L2(0.2, 0.3, 0.1);
  eso.configure(L1, L2, sh);
  eso.reset();
  const V3 p0(1.0, -2.0, 3.0), u(0.1, -0.2, 0.3);
  ASSERT_TRUE(eso.update(p0, u, 0.01));
  // First call: ξ1 := p so v̂ = 0; stage 2: Δ̂ = G(0 − 0) = 0, ξ2 = u dt.
  EXPECT_TRUE(eso.stage1State().isApprox(p0));
  EXPECT_TRUE(eso.velocityEstimate().isZero());
  EXPECT_TRUE(eso.estimate().isZero());
  EXPECT_TRUE(eso.stage2State().isApprox(u * 0.01));
  // Second call, recomputed by hand per axis with stage 2 fed stage 1's NEW v̂.
  const V3 p1(1.05, -2.1, 3.2);
  const double dt = 0.02;
  V3 xi1 = eso.stage1State(), xi2 = eso.stage2State();
  ASSERT_TRUE(eso.update(p1, u, dt));
  for (int i = 0; i < 3; ++i) {
    const double vh = referenceGain(p1(i) - xi1(i), L1(i)) / sh.eps;
    const double x1 = xi1(i) + vh * dt;
    const double dh = referenceGain(vh - xi2(i), L2(i)) / sh.eps;
    const double x2 = xi2(i) + (dh + u(i)) * dt;
    EXPECT_NEAR(eso.velocityEstimate()(i), vh, 1e-14);
    EXPECT_NEAR(eso.stage1State()(i), x1, 1e-14);
    EXPECT_NEAR(eso.estimate()(i), dh, 1e-14);
    EXPECT_NEAR(eso.stage2State()(i), x2, 1e-14);
  }
}

TEST(CascadeEso, DtIsClampedToTheFlightCodeRange) {
  fl::CascadeEso<double> a, b;
  const V3 L = V3::Constant(0.5);
  a.configure(L, L, {});
  b.configure(L, L, {});
  a.reset();
  b.reset();
  a.update(V3::Zero(), V3::Zero(), 0.01);
  b.update(V3::Zero(), V3::Zero(), 0.01);
  a.update(V3::Constant(0.1), V3::Zero(), 0.5);   // clamped to 0.04
  b.update(V3::Constant(0.1), V3::Zero(), 0.04);
  EXPECT_TRUE(a.stage1State().isApprox(b.stage1State()));
}

TEST(CascadeEso, ConvergesToAConstantDisturbanceOfADoubleIntegrator) {
  // p'' = u + Δ exactly integrated; with fast gains the stage-2 estimate must reach Δ.
  fl::CascadeEso<double> eso;
  eso.configure(V3::Constant(2.0), V3::Constant(2.0), {});
  eso.reset();
  const V3 delta(0.5, -0.3, 0.2), u(0.1, 0.0, -0.1);
  V3 p = V3::Zero(), v = V3::Zero();
  const double dt = 0.01;
  for (int k = 0; k < 3000; ++k) {
    eso.update(p, u, dt);
    p += v * dt + 0.5 * (u + delta) * dt * dt;
    v += (u + delta) * dt;
  }
  EXPECT_LT((eso.estimate() - delta).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((eso.velocityEstimate() - v).cwiseAbs().maxCoeff(), 0.05 * v.cwiseAbs().maxCoeff());
}

TEST(RateEso, LatchesTheRateAndClampsTheEstimateAfterTheUpdate) {
  fl::RateEso<double> eso;
  eso.configure(V3::Constant(100.0), {}, 20.0);
  eso.reset();
  const V3 w0(0.1, 0.2, 0.3);
  eso.update(w0, V3::Zero(), 0.004);
  EXPECT_TRUE(eso.state().isApprox(w0));
  EXPECT_TRUE(eso.estimate().isZero());
  // A 1 rad/s jump: G = 100 · g(1) / 1 ≈ 100/(0.3 + 0.25 sech 1)... far above 20: clamped, but
  // ξ is integrated with the unclamped value.
  const V3 w1 = w0 + V3::Constant(1.0);
  const V3 xi = eso.state();
  eso.update(w1, V3::Zero(), 0.004);
  const double d = referenceGain(1.0, 100.0);
  ASSERT_GT(d, 20.0);
  EXPECT_TRUE(eso.estimate().isApprox(V3::Constant(20.0)));
  EXPECT_NEAR(eso.state()(0), xi(0) + d * 0.004, 1e-12);
}

TEST(WeightedPreset, StartsAtWTimesTheErrorWithCFromB) {
  fl::WeightedPreset<double> pre;
  fl::WeightedPresetParams<double> p;  // l 1, w 0.1, eps 0.05, k 1, c_div 2
  p.k = 0.5;
  pre.configure(p);
  const V3 e(1.0, -2.0, 0.3), ed(0.4, 0.0, -1.0), sp(0.0, 0.0, -1.5);
  const auto s = pre.step(e, ed, sp, 0.01);
  for (int i = 0; i < 3; ++i) {
    const double b = 0.1 * e(i) + 0.1 * ed(i);
    EXPECT_NEAR(pre.b()(i), b, 1e-15);
    EXPECT_NEAR(pre.c()(i), std::fabs(b) / 2 + 0.05, 1e-15);
    EXPECT_NEAR(s.beta(i), 0.1 * e(i), 1e-15);
    EXPECT_NEAR(s.k_beta(i), 0.5 * 0.1 * e(i), 1e-15);
    EXPECT_NEAR(s.k_beta_dot(i), 0.5 * 0.1 * ed(i), 1e-15);
  }
}

TEST(WeightedPreset, MatchesTheReferenceClosedFormAndItsDerivatives) {
  fl::WeightedPreset<double> pre;
  fl::WeightedPresetParams<double> p;
  p.l = V3(1.0, 2.0, 0.5);
  pre.configure(p);
  const V3 e(1.0, -2.0, 0.3), ed(0.4, 3.0, -1.0), sp(0.0, 0.0, -1.5);
  pre.step(e, ed, sp, 0.01);
  const double dt = 0.01;
  fl::WeightedPresetSample<double> s;
  for (int k = 0; k < 70; ++k) s = pre.step(e, ed, sp, dt);  // same setpoint: no restart
  const double t = 70 * dt;
  for (int i = 0; i < 3; ++i) {
    const double l = p.l(i), e0 = 0.1 * e(i), b = l * e0 + 0.1 * ed(i), c = std::fabs(b) / 2 + 0.05;
    const double beta = e0 * std::exp(-l * t) + b / c * (1 - std::exp(-c * t)) * std::exp(-l * t);
    const double bd = -l * beta + b * std::exp(-(l + c) * t);
    const double bdd = -l * bd - b * (l + c) * std::exp(-(l + c) * t);
    EXPECT_NEAR(pre.time()(i), t, 1e-12);
    EXPECT_NEAR(s.beta(i), beta, 1e-12);
    EXPECT_NEAR(s.k_beta_dot(i), bd, 1e-12);
    EXPECT_NEAR(s.k_beta_ddot(i), bdd, 1e-12);
  }
}

TEST(WeightedPreset, RestartsOnlyTheAxisWhoseSetpointSteppedByEps) {
  fl::WeightedPreset<double> pre;
  pre.configure({});
  V3 sp(0.0, 0.0, -1.5);
  pre.step(V3::Constant(1.0), V3::Zero(), sp, 0.01);
  // A ramp of 0.049 per cycle (< eps) never restarts.
  for (int k = 0; k < 10; ++k) {
    sp(0) += 0.049;
    pre.step(V3::Constant(1.0), V3::Zero(), sp, 0.01);
  }
  EXPECT_NEAR(pre.time()(0), 0.1, 1e-12);
  sp(1) += 0.05;  // a step of exactly eps on y
  pre.step(V3(1.0, 2.0, 1.0), V3::Zero(), sp, 0.01);
  EXPECT_NEAR(pre.time()(0), 0.11, 1e-12);
  EXPECT_EQ(pre.time()(1), 0.0);
  EXPECT_NEAR(pre.time()(2), 0.11, 1e-12);
  EXPECT_NEAR(pre.beta0()(1), 0.2, 1e-15);   // re-latched w·e on y
  EXPECT_NEAR(pre.beta0()(0), 0.1, 1e-15);   // x kept
  // Attitude mode: a step on one component restarts all three.
  fl::WeightedPresetParams<double> q;
  q.c_div = 0.1;
  q.restart_all_axes = true;
  pre.configure(q);
  V3 qd = V3::Zero();
  pre.step(V3::Constant(0.1), V3::Zero(), qd, 0.004);
  pre.step(V3::Constant(0.1), V3::Zero(), qd, 0.004);
  qd(2) = 0.06;
  pre.step(V3::Constant(0.2), V3::Zero(), qd, 0.004);
  EXPECT_TRUE(pre.time().isZero());
  EXPECT_NEAR(pre.c()(0), std::fabs(0.1 * 0.2) / 0.1 + 0.05, 1e-15);
}

TEST(ProtectedInjection, ClampLowPassAndSoftDeadZoneAsSpecified) {
  fl::ProtectedInjection<double> inj;
  inj.configure({});
  const bool on[3] = {true, true, true};
  const double dt = 0.01, a = std::exp(-2 * M_PI * 1.5 * dt);
  const V3 x(5.0, -0.5, 0.01);  // x clamps to 1.5; z stays inside the dead zone
  double y[3] = {0, 0, 0};
  const double lim[3] = {1.5, 1.5, 2.0};
  V3 out;
  for (int k = 0; k < 50; ++k) {
    out = inj.step(x, on, dt);
    for (int i = 0; i < 3; ++i) {
      const double xc = std::fmax(-lim[i], std::fmin(lim[i], x(i)));
      y[i] = a * y[i] + (1 - a) * xc;
      const double o = std::copysign(std::fmax(std::fabs(y[i]) - 0.03, 0.0), y[i]);
      if (std::fabs(o) <= 1e-6) y[i] *= 0.95;
      EXPECT_NEAR(out(i), o, 1e-14);
    }
  }
  for (int k = 0; k < 1000; ++k) out = inj.step(x, on, dt);
  EXPECT_NEAR(out(0), 1.5 - 0.03, 1e-9);
  EXPECT_NEAR(out(1), -0.5 + 0.03, 1e-9);
  EXPECT_EQ(out(2), 0.0);
  const bool off[3] = {false, true, true};
  out = inj.step(x, off, dt);
  EXPECT_EQ(out(0), 0.0);
  EXPECT_EQ(inj.filterState()(0), 0.0);
}

TEST(HoverThrust, HoverGivesMinusHAndUpwardAccelerationScalesIt) {
  fl::ThrustParams<double> p;
  p.hover = 0.47;
  V3 thr = fl::hoverThrustMapping(V3(V3::Zero()), p);
  EXPECT_TRUE(thr.isApprox(V3(0, 0, -0.47)));
  // a_z = −g/2 (up): T_c = (−0.5 h − h) / 1.
  thr = fl::hoverThrustMapping(V3(0, 0, -0.5 * 9.80665), p);
  EXPECT_NEAR(thr(2), -1.5 * 0.47, 1e-12);
  // Strong downward acceleration: thrust held at T_min.
  thr = fl::hoverThrustMapping(V3(0, 0, 50.0), p);
  EXPECT_NEAR(thr(2), -0.12, 1e-12);
}

TEST(HoverThrust, HorizontalAccelerationTiltsTowardsItWithinTheTiltLimit) {
  fl::ThrustParams<double> p;
  p.hover = 0.5;
  const V3 a(2.0, 0.0, 0.0);
  const V3 thr = fl::hoverThrustMapping(a, p);
  EXPECT_GT(thr(0), 0.0);  // the thrust (upwards) leans towards +x to accelerate +x
  const V3 bz = V3(-2.0, 0.0, 9.8066).normalized();
  EXPECT_NEAR(thr(2), bz(2) * (-0.5 / bz(2)), 1e-12);  // vertical part stays −h
  const V3 big = fl::hoverThrustMapping(V3(100.0, 0.0, 0.0), p);
  const double tilt = std::acos(-big(2) / big.norm());
  EXPECT_NEAR(tilt, 45.0 * M_PI / 180.0, 1e-9);
  // Vertical priority: |thr_xy| <= sqrt(T_max² − thr_z²).
  p.thr_max = 0.6;
  const V3 lim = fl::hoverThrustMapping(V3(100.0, 0.0, -5.0), p);
  EXPECT_LE(lim.norm(), 0.6 + 1e-12);
}

TEST(ComFeedforward, TwoLinkArmMatchesAHandComputation) {
  // Mount 0.1 m below the base CoM (FRD +z), frame A = body frame. Joint 1 about y at the mount,
  // link 1 (1 kg) CoM 0.2 m along its z; joint 2 at 0.4 m along link 1's z, about y, link 2 (0.5 kg)
  // CoM 0.1 m along its z; a 0.2 kg tool at 0.15 m along link 6's z (links 3-6 massless, fixed).
  fl::ArmModel<double> arm;
  arm.mount_pos_B = V3(0, 0, 0.1);
  arm.axis[0] = V3::UnitY();
  arm.mass[0] = 1.0;
  arm.com[0] = V3(0, 0, 0.2);
  arm.origin_pos[1] = V3(0, 0, 0.4);
  arm.axis[1] = V3::UnitY();
  arm.mass[1] = 0.5;
  arm.com[1] = V3(0, 0, 0.1);
  arm.tool_mass = 0.2;
  arm.tool_com = V3(0, 0, 0.15);
  arm.total_mass = 5.0;
  arm.n_joints = 6;
  fl::JointVector<double> q = fl::JointVector<double>::Zero();
  q(0) = 0.3;
  q(1) = -0.7;
  // Rot_y(θ) e3 = (sin θ, 0, cos θ).
  auto dir = [](double th) { return V3(std::sin(th), 0, std::cos(th)); };
  const V3 r1 = V3(0, 0, 0.1) + 0.2 * dir(0.3);
  const V3 j2 = V3(0, 0, 0.1) + 0.4 * dir(0.3);
  const V3 r2 = j2 + 0.1 * dir(0.3 - 0.7);
  const V3 rt = j2 + 0.15 * dir(0.3 - 0.7);
  const V3 M = 1.0 * r1 + 0.5 * r2 + 0.2 * rt;
  EXPECT_TRUE(arm.firstMoment(q).isApprox(M, 1e-14));
  EXPECT_TRUE(arm.comOffset(q).isApprox(M / 5.0, 1e-14));
  // The same arm as a 2-joint chain (the tool on link 2): the same moment; the angles of joints
  // the chain does not have are never read.
  arm.n_joints = 2;
  q(5) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(arm.firstMoment(q).isApprox(M, 1e-14));
  // No arm joints: the tool sits on the mount frame.
  arm.n_joints = 0;
  const V3 M0 = 0.2 * (V3(0, 0, 0.1) + V3(0, 0, 0.15));
  EXPECT_TRUE(arm.firstMoment(q).isApprox(M0, 1e-14));
}

TEST(ComFeedforward, RateTermIsTheGravityTorqueOfTheOffsetAndVelocityTermTheCentripetal) {
  const V3 pC(0.02, -0.01, 0.05);
  const double m = 7.9;
  const M3 I = V3(0.3, 0.4, 0.5).asDiagonal();
  const M3 R = pregme::rotationFromRotvec<double>(V3(0.1, -0.2, 0.3));
  // Gravity in the body frame, its torque about the base CoM, divided by I.
  const V3 gB = R.transpose() * V3(0, 0, 9.8066);
  const V3 tau = V3(pC.y() * gB.z() - pC.z() * gB.y(), pC.z() * gB.x() - pC.x() * gB.z(),
                    pC.x() * gB.y() - pC.y() * gB.x()) * m;
  const V3 dw = fl::comRateFeedforward(pC, m, R, M3(I.inverse()));
  EXPECT_TRUE(dw.isApprox(V3(tau.x() / 0.3, tau.y() / 0.4, tau.z() / 0.5), 1e-12));
  // Level attitude, CoM straight below: no gravity torque.
  EXPECT_TRUE(fl::comRateFeedforward(V3(0, 0, 0.05), m, M3(M3::Identity()), M3(I.inverse())).isZero(1e-15));
  // Spin about z at 2 rad/s with the CoM 0.1 m forward: ω×(ω×p) = −4·0.1 x, so Δv_c = +0.4 x.
  const V3 dv = fl::comVelocityFeedforward(V3(0.1, 0, 0), m, V3(0, 0, 2.0), M3(M3::Identity()));
  EXPECT_TRUE(dv.isApprox(V3(0.4, 0, 0), 1e-14));
  // Off below the thresholds.
  EXPECT_TRUE(fl::comRateFeedforward(V3(V3::Constant(1e-8)), m, R, M3(I.inverse())).isZero());
  EXPECT_TRUE(fl::comVelocityFeedforward(pC, 0.05, V3(1, 1, 1), R).isZero());
}
