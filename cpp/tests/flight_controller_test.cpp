// pregme-flight controller: cycle order (one-step-delayed estimate), hover command, held command on
// invalid input, and the height gate.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pregme/flight/controller.hpp"

namespace fl = pregme::flight;
using V3 = pregme::Vec3<double>;

namespace {
fl::FlightParams<double> params() {
  fl::FlightParams<double> p;
  p.preset_p.k = 0.0;  // β off: z = e, so the law is easy to recompute
  p.preset_q.k = 0.0;
  p.L1 = V3::Constant(2.0);
  p.L2 = V3::Constant(2.0);
  p.eso_height_gate = false;
  p.thrust.hover = 0.5;
  return p;
}
}  // namespace

TEST(FlightController, LawUsesThePreviousCyclesEstimateThenUpdatesTheObserver) {
  fl::FlightController<double> c(params());
  fl::FlightState<double> x;
  x.p_W = V3(0.1, -0.2, -2.0);
  fl::FlightSetpoint<double> sp;
  sp.p_W = V3(0.0, 0.0, -2.0);
  ASSERT_TRUE(c.reset(x, sp));
  for (int k = 0; k < 5; ++k) {
    x.p_W += V3(0.003, -0.001, 0.002);  // moving: the observer estimate changes every cycle
    x.v_W = V3(0.3, -0.1, 0.2);
    const V3 before = c.positionEso().estimate();
    c.update(x, sp, 0.01, true);
    const auto& d = c.diagnostics();
    const V3 e = x.p_W - sp.p_W, ed = x.v_W;
    const fl::FlightParams<double> p = params();
    const V3 s = ed + p.Lambda_p.cwiseProduct(e);
    const V3 expected = -(p.K_p.cwiseProduct(s) + p.Lambda_p.cwiseProduct(ed) + before);
    EXPECT_TRUE(d.a_cmd.isApprox(expected, 1e-12)) << "cycle " << k;
    EXPECT_FALSE(c.positionEso().estimate().isApprox(before));  // updated after the law
  }
}

TEST(FlightController, HoverAtTheSetpointGivesHoverThrustAndNoTorque) {
  fl::FlightController<double> c(params());
  fl::FlightState<double> x;
  x.p_W = V3(0, 0, -2);
  fl::FlightSetpoint<double> sp;
  sp.p_W = x.p_W;
  ASSERT_TRUE(c.reset(x, sp));
  const auto& o = c.update(x, sp, 0.004, true);
  EXPECT_NEAR(o.thrust_norm, 0.5, 1e-12);
  EXPECT_LT(o.torque_norm.cwiseAbs().maxCoeff(), 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(o.rotor_thrust(i), 0.5 * 20.0, 1e-9);
}

TEST(FlightController, VerticalThrustSlewsAtMostItsRateAndThenReachesTheUnslewedValue) {
  // A 1 m setpoint step downwards drives thr_z from hover (−0.5) to the thrust floor (−thr_min):
  // with thrust_z_slew = 10/s each 0.01 s position cycle moves it by at most 0.1; without a slew
  // limit the first cycle jumps there.
  auto run = [](double slew, std::vector<double>& thr_z) {
    fl::FlightParams<double> p = params();
    p.thrust_z_slew = slew;
    fl::FlightController<double> c(p);
    fl::FlightState<double> x;
    x.p_W = V3(0, 0, -2);
    fl::FlightSetpoint<double> sp;
    sp.p_W = x.p_W;
    ASSERT_TRUE(c.reset(x, sp));
    thr_z.push_back(c.diagnostics().thr(2));
    sp.p_W = V3(0, 0, -1);
    for (int k = 0; k < 8; ++k) {
      c.update(x, sp, 0.01, true);
      thr_z.push_back(c.diagnostics().thr(2));
    }
  };
  std::vector<double> slewed, free;
  run(10.0, slewed);
  run(0.0, free);
  const double floor = -params().thrust.thr_min;
  EXPECT_NEAR(slewed.front(), -0.5, 1e-12);
  EXPECT_NEAR(free[1], floor, 1e-12);               // no limit: at the floor in one cycle
  for (size_t k = 1; k < slewed.size(); ++k) {
    EXPECT_LE(std::abs(slewed[k] - slewed[k - 1]), 0.1 + 1e-12) << "cycle " << k;
  }
  EXPECT_NEAR(slewed[1], -0.4, 1e-12);              // one full step of 10/s · 0.01 s
  EXPECT_NEAR(slewed.back(), floor, 1e-12);         // 0.38 from hover: there after four cycles
}

TEST(FlightController, InvalidInputHoldsTheCommandAndFlagsIt) {
  fl::FlightController<double> c(params());
  fl::FlightState<double> x;
  x.p_W = V3(0.2, 0, -2);
  fl::FlightSetpoint<double> sp;
  sp.p_W = V3(0, 0, -2);
  ASSERT_TRUE(c.reset(x, sp));
  const fl::FlightOutput<double> good = c.update(x, sp, 0.004, true);
  x.omega_B(1) = std::nan("");
  const auto& held = c.update(x, sp, 0.004, true);
  EXPECT_TRUE(held.rotor_thrust.isApprox(good.rotor_thrust));
  EXPECT_TRUE(c.flags() & fl::kFlightInvalidInput);
  EXPECT_TRUE(held.rotor_thrust.allFinite());
}

TEST(FlightController, HeightGateKeepsTheObserversOffBelowOneMetre) {
  fl::FlightParams<double> p = params();
  p.eso_height_gate = true;
  fl::FlightController<double> c(p);
  fl::FlightState<double> x;
  x.p_W = V3(0.1, 0, -0.8);  // 0.8 m up: gated
  fl::FlightSetpoint<double> sp;
  sp.p_W = V3(0, 0, -0.8);
  ASSERT_TRUE(c.reset(x, sp));
  for (int k = 0; k < 10; ++k) { x.p_W(0) += 0.01; c.update(x, sp, 0.01, true); }
  EXPECT_TRUE(c.flags() & fl::kFlightEsoGated);
  EXPECT_TRUE(c.positionEso().estimate().isZero());
  x.p_W(2) = -1.5;  // above 1 m: running
  sp.p_W(2) = -1.5;
  for (int k = 0; k < 10; ++k) { x.p_W(0) += 0.01; c.update(x, sp, 0.01, true); }
  EXPECT_FALSE(c.flags() & fl::kFlightEsoGated);
  EXPECT_FALSE(c.positionEso().estimate().isZero());
}

TEST(FlightController, SinglePrecisionGivesTheSameHoverCommand) {
  fl::FlightParams<float> p;
  p.thrust.hover = 0.5f;
  p.eso_height_gate = false;
  fl::FlightController<float> c(p);
  fl::FlightState<float> x;
  x.p_W = pregme::Vec3<float>(0.05f, 0.0f, -2.0f);
  fl::FlightSetpoint<float> sp;
  sp.p_W = pregme::Vec3<float>(0.0f, 0.0f, -2.0f);
  ASSERT_TRUE(c.reset(x, sp));
  fl::FlightController<double> cd(params());
  fl::FlightParams<double> pd;
  pd.thrust.hover = 0.5;
  pd.eso_height_gate = false;
  cd.configure(pd);
  fl::FlightState<double> xd;
  xd.p_W = V3(0.05, 0.0, -2.0);
  fl::FlightSetpoint<double> spd;
  spd.p_W = V3(0.0, 0.0, -2.0);
  ASSERT_TRUE(cd.reset(xd, spd));
  for (int k = 0; k < 50; ++k) {
    const auto& of = c.update(x, sp, 0.004f, k % 2 == 0);
    const auto& od = cd.update(xd, spd, 0.004, k % 2 == 0);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(static_cast<double>(of.rotor_thrust(i)), od.rotor_thrust(i), 1e-3);
  }
}

TEST(FlightController, AttitudeTorqueIsThePapersLawWithTheYawRateFeedforwardOnly) {
  // Hover at the setpoint gives R_d = I (ψ_d = 0), so q̃ is the measured attitude. With the rate
  // observer off (L = 0), preset off (k = 0) and ψ̇_d = 0, recompute
  //   τ = 2 I Q⁻¹(−f − Λ ż − K s),  f = ½ Q' ω − ½ Q I⁻¹(ω × I ω),  z = q̃_v, ż = ½ Q ω, s = ż + Λ z.
  fl::FlightParams<double> p = params();
  p.L_w.setZero();
  p.flip_quaternion = true;
  p.inertia = V3(0.3, 0.4, 0.5).asDiagonal();
  fl::FlightController<double> c(p);
  fl::FlightState<double> x;
  x.p_W = V3(0, 0, -2);
  fl::FlightSetpoint<double> sp;
  sp.p_W = x.p_W;
  ASSERT_TRUE(c.reset(x, sp));
  const V3 axis = V3(0.3, -0.5, 0.8).normalized();
  const double half = 0.5 * 0.2;
  x.q_WB = pregme::Vec4<double>(std::cos(half), std::sin(half) * axis.x(), std::sin(half) * axis.y(),
                                std::sin(half) * axis.z());
  x.omega_B = V3(0.4, -0.3, 0.2);
  c.update(x, sp, 0.004, false);  // attitude tick only: R_d stays I from the hover position tick
  const auto& d = c.diagnostics();
  ASSERT_TRUE(d.R_d.isApprox(pregme::Mat3<double>::Identity(), 1e-12));
  const double q0 = x.q_WB(0);
  const V3 qv = x.q_WB.tail<3>(), w = x.omega_B;
  auto skew = [](const V3& v) {
    pregme::Mat3<double> m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
  };
  const pregme::Mat3<double> Q = q0 * pregme::Mat3<double>::Identity() + skew(qv);
  const V3 qv_dot = 0.5 * Q * w;
  const double q0_dot = -0.5 * qv.dot(w);
  const pregme::Mat3<double> Q_dot = q0_dot * pregme::Mat3<double>::Identity() + skew(qv_dot);
  const pregme::Mat3<double> I = p.inertia;
  const V3 f = 0.5 * Q_dot * w - 0.5 * Q * (I.inverse() * w.cross(I * w));
  const V3 s = qv_dot + p.Lambda_q.cwiseProduct(qv);
  const V3 tau = 2.0 * I * (Q.inverse() * (-f - p.Lambda_q.cwiseProduct(qv_dot) - p.K_q.cwiseProduct(s)));
  EXPECT_TRUE(d.tau.isApprox(tau, 1e-10)) << d.tau.transpose() << " vs " << tau.transpose();
  // A positive roll error gives a negative roll torque (it turns the vehicle back).
  EXPECT_LT(d.tau.x() * qv.x(), 0.0);
}

// ---- Sensor validity (controller.hpp, "Sensor validity") --------------------------------------

namespace {
/// A controller after 0.5 s creeping north at 0.3 m/s (non-zero v̂ and Δ̂); x is the last state.
fl::FlightController<double> warmFlight(fl::FlightState<double>& x, fl::FlightSetpoint<double>& sp) {
  fl::FlightController<double> c(params());
  x.p_W = V3(0.0, 0.0, -2.0);
  x.v_W = V3(0.3, 0.0, 0.0);
  x.omega_B = V3(0.05, -0.02, 0.01);
  sp.p_W = V3(0.0, 0.0, -2.0);
  EXPECT_TRUE(c.reset(x, sp));
  for (int k = 1; k <= 125; ++k) {
    if (k % 5 == 0) x.p_W(0) += 0.006;  // a position sample every 5th tick (20 ms): 0.3 m/s
    c.update(x, sp, 0.004, k % 5 == 0);
  }
  return c;
}
}  // namespace

TEST(FlightController, StalePositionFreezesTheCesoAndHoldsTheAttitudeSetpointAndThrust) {
  fl::FlightState<double> x;
  fl::FlightSetpoint<double> sp;
  fl::FlightController<double> c = warmFlight(x, sp);
  const V3 xi1 = c.positionEso().stage1State(), xi2 = c.positionEso().stage2State();
  const auto d0 = c.diagnostics();
  const double thrust0 = c.lastOutput().thrust_norm;
  ASSERT_GT(c.positionEso().velocityEstimate().norm(), 1e-3);
  fl::FlightState<double> bad = x;
  bad.p_W = V3(std::nan(""), 1e308, -INFINITY);
  bad.v_W = V3(std::nan(""), 0, 0);
  for (int k = 0; k < 75; ++k) {  // 0.3 s: flagged invalid, then valid but too old
    fl::FlightHealth<double> h;
    h.position_valid = k >= 25;
    h.position_age = k >= 25 ? 0.11 : 0.0;
    const auto& o = c.update(bad, sp, 0.004, k % 5 == 0, h);
    ASSERT_TRUE(c.flags() & fl::kFlightPositionStale);
    ASSERT_FALSE(c.flags() & fl::kFlightInvalidInput);
    ASSERT_TRUE(o.rotor_thrust.allFinite());
    ASSERT_EQ(o.thrust_norm, thrust0);
  }
  EXPECT_EQ(c.positionEso().stage1State(), xi1);
  EXPECT_EQ(c.positionEso().stage2State(), xi2);
  EXPECT_EQ(c.diagnostics().R_d, d0.R_d);
  EXPECT_EQ(c.diagnostics().a_cmd, d0.a_cmd);
}

TEST(FlightController, AfterAStalePositionTheCesoResumesAsIfThePositionHadNotMoved) {
  // Twin A: 0.3 s outage, the vehicle moves 9 cm meanwhile; twin B: no outage, the same held
  // sample at the resume tick. A re-based observer gives B's v̂ and Δ̂; without the validity
  // flag (the outage seen only as missing ticks) v̂ jumps.
  fl::FlightState<double> xa, xb, xc;
  fl::FlightSetpoint<double> sp;
  fl::FlightController<double> a = warmFlight(xa, sp);
  fl::FlightController<double> b = warmFlight(xb, sp);
  fl::FlightController<double> c = warmFlight(xc, sp);
  const V3 v_hat0 = a.positionEso().velocityEstimate();
  fl::FlightHealth<double> stale;
  stale.position_valid = false;
  for (int k = 0; k < 75; ++k) {
    a.update(xa, sp, 0.004, false, stale);
    c.update(xc, sp, 0.004, false);
  }
  xa.p_W(0) += 0.09;
  xc.p_W(0) += 0.09;
  a.update(xa, sp, 0.004, true);
  b.update(xb, sp, 0.004, true);
  c.update(xc, sp, 0.004, true);
  EXPECT_FALSE(a.flags() & fl::kFlightPositionStale);
  EXPECT_TRUE(a.positionEso().velocityEstimate().isApprox(b.positionEso().velocityEstimate(), 1e-12));
  EXPECT_TRUE(a.positionEso().estimate().isApprox(b.positionEso().estimate(), 1e-12));
  EXPECT_LT((a.positionEso().velocityEstimate() - v_hat0).norm(), 0.05);  // B: one still sample
  EXPECT_GT((c.positionEso().velocityEstimate() - v_hat0).norm(), 0.1);
}

TEST(FlightController, InvalidImuHoldsTheCommandFreezesBothObserversAndResumesWithoutAJump) {
  fl::FlightState<double> x;
  fl::FlightSetpoint<double> sp;
  fl::FlightController<double> c = warmFlight(x, sp);
  const fl::FlightOutput<double> held = c.lastOutput();
  const V3 xi = c.rateEso().state(), xi1 = c.positionEso().stage1State();
  const V3 delta_w0 = c.rateEso().estimate();
  fl::FlightState<double> bad = x;
  bad.q_WB = pregme::Vec4<double>(std::nan(""), 0, 0, 0);
  bad.omega_B = V3(INFINITY, 0, 0);
  fl::FlightHealth<double> h;
  h.imu_valid = false;
  for (int k = 0; k < 25; ++k) {  // 0.1 s, with position ticks
    const auto& o = c.update(bad, sp, 0.004, k % 5 == 0, h);
    ASSERT_TRUE(c.flags() & fl::kFlightImuInvalid);
    ASSERT_FALSE(c.flags() & fl::kFlightInvalidInput);
    ASSERT_EQ(o.rotor_thrust, held.rotor_thrust);
  }
  EXPECT_EQ(c.rateEso().state(), xi);
  EXPECT_EQ(c.positionEso().stage1State(), xi1);
  // Back with a rate 0.5 rad/s away: δ̂ is re-based, not kicked by the rate change.
  x.omega_B += V3(0.5, -0.3, 0.2);
  const auto& o = c.update(x, sp, 0.004, false);
  EXPECT_FALSE(c.flags() & fl::kFlightImuInvalid);
  EXPECT_TRUE(o.rotor_thrust.allFinite());
  EXPECT_LT((c.rateEso().estimate() - delta_w0).norm(), 0.05);
}
