// pregme-flight controller: cycle order (one-step-delayed estimate), hover command, held command on
// invalid input, and the height gate.
#include <gtest/gtest.h>

#include <cmath>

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
