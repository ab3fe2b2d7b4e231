// Tests of the PreGME controller (pregme/controller.hpp): hover, closed loop on ideal rigid-body
// dynamics with a bounded smooth coupling, the ablation switches, float vs double, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <utility>
#include <vector>

#include "paper_vehicle.hpp"
#include "pregme/controller.hpp"

namespace {

using namespace pregme;

constexpr double kMass = paper_vehicle::kMass;
constexpr double kG = paper_vehicle::kGravity;
constexpr double kAttDt = 1.0 / 250.0;   // attitude loop, s
constexpr double kPhysDt = 1.0 / 1000.0; // plant integration, s

// The paper's gains; with `tuned` the observers of the `tuned` preset (eps_v 0.05, eps_w 0.03, alpha 1).
template <typename S>
ControllerParams<S> paperParams(bool tuned) {
  ControllerParams<S> p = paper_vehicle::params<S>();
  p.position.envelope.rho0.setConstant(S(3));
  p.position.envelope.rho_inf.setConstant(S(0.05));
  p.position.envelope.l.setConstant(S(1));
  p.position.envelope.c.setConstant(S(5));
  p.position.alpha.setConstant(S(tuned ? 1.0 : 0.1));
  p.position.eps.setConstant(S(tuned ? 0.05 : 0.5));
  p.position.K.setConstant(S(3));
  p.position.Lambda.setConstant(S(3));
  p.attitude.envelope.rho0.setConstant(S(0.4));
  p.attitude.envelope.rho_inf.setConstant(S(0.06));
  p.attitude.envelope.l.setConstant(S(1));
  p.attitude.envelope.c.setConstant(S(5));
  p.attitude.alpha.setConstant(S(1));
  p.attitude.eps.setConstant(S(tuned ? 0.03 : 0.25));
  p.attitude.K << S(12), S(12), S(10);
  p.attitude.Lambda << S(14), S(14), S(10);
  return p;
}

// Ideal rigid body: p' = v, v' = −T R n/m + g n + Δ_v, R' = R[ω]x, ω' = I⁻¹(τ − ω×Iω) + Δ_ω,
// RK4 with (T, τ) held over each step. Δ is bounded and smooth.
struct RigidBody {
  Vec3<double> p = Vec3<double>::Zero(), v = Vec3<double>::Zero(), w = Vec3<double>::Zero();
  Vec4<double> q = Vec4<double>(1, 0, 0, 0);
  Mat3<double> I = paper_vehicle::inertiaDiagonal<double>().asDiagonal();
  double coupling_scale = 1.0;
  double motor_tau = 0.0;                 // first-order lag of thrust and torque behind the command, s
  double T_act = kMass * kG;              // what the rotors produce (hover at the start)
  Vec3<double> tau_act = Vec3<double>::Zero();

  // The rotors' first-order lag (exact over h; thrust and torque are linear in the rotor thrusts).
  void lag(double h, double T_cmd, const Vec3<double>& tau_cmd) {
    const double a = motor_tau > 0 ? std::exp(-h / motor_tau) : 0.0;
    T_act = T_cmd + a * (T_act - T_cmd);
    tau_act = tau_cmd + a * (tau_act - tau_cmd);
  }

  Vec3<double> deltaV(double t) const {
    return coupling_scale * Vec3<double>(0.8 * std::sin(2 * M_PI * 0.7 * t), 0.6 * std::cos(2 * M_PI * 0.5 * t) - 0.6,
                                         0.5 * std::sin(2 * M_PI * 1.1 * t));
  }
  Vec3<double> deltaW(double t) const {
    return coupling_scale * Vec3<double>(3.0 * std::sin(2 * M_PI * 1.0 * t), 2.0 * std::sin(2 * M_PI * 0.8 * t),
                                         1.0 * std::sin(2 * M_PI * 0.6 * t));
  }

  struct D { Vec3<double> p, v, w; Vec4<double> q; };
  D deriv(double t, const Vec3<double>& vv, const Vec4<double>& qq, const Vec3<double>& ww, double T,
          const Vec3<double>& tau) const {
    const Mat3<double> R = rotationFromQuat(qq);
    D d;
    d.p = vv;
    d.v = -T * Vec3<double>(R.col(2)) / kMass + kG * Vec3<double>::UnitZ() + deltaV(t);
    d.q = 0.5 * quatMultiply(qq, Vec4<double>(0, ww(0), ww(1), ww(2)));
    d.w = I.inverse() * (tau - ww.cross(I * ww)) + deltaW(t);
    return d;
  }

  void step(double t, double h, double T, const Vec3<double>& tau) {
    const D k1 = deriv(t, v, q, w, T, tau);
    const D k2 = deriv(t + h / 2, v + h / 2 * k1.v, q + h / 2 * k1.q, w + h / 2 * k1.w, T, tau);
    const D k3 = deriv(t + h / 2, v + h / 2 * k2.v, q + h / 2 * k2.q, w + h / 2 * k2.w, T, tau);
    const D k4 = deriv(t + h, v + h * k3.v, q + h * k3.q, w + h * k3.w, T, tau);
    p += h / 6 * (k1.p + 2 * k2.p + 2 * k3.p + k4.p);
    v += h / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    q += h / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
    w += h / 6 * (k1.w + 2 * k2.w + 2 * k3.w + k4.w);
    q.normalize();
  }
};

struct LoopStats {
  double worst_envelope_ratio_p = 0;  // max over t, i of |p̃_i| / ρ_p,i(t)
  double worst_envelope_ratio_q = 0;  // max over t, i of |q̃_v,i| / ρ_q,i(t)
  double worst_deviation_p = 0;       // max |p̃ − β_p|
  double late_deviation_p = 0;        // max |p̃ − β_p| from 2 s after the step on
  double final_error = 0;             // ‖p̃‖ at the end
  double eso_v_rms = 0;               // RMS of Δ̂_v − Δ_v over the last half
  double eso_w_rms = 0;               // RMS of Δ̂_ω − Δ_ω over the last half
  double worst_tilt = 0;              // max tilt of the thrust vector T_vec the law sent on, rad
  std::uint32_t flags_seen = 0;       // OR of every status word
  std::vector<Vec3<double>> positions;
  bool all_finite = true;
};

// Hover at the start point for kHoverS, then a setpoint step to `target` (a new manoeuvre:
// the position envelope and preset trajectory restart), flown for `duration` seconds.
constexpr double kHoverS = 1.0;
const bool kDebug = std::getenv("PREGME_TEST_DEBUG") != nullptr;  // print each flight's numbers

template <typename S>
LoopStats flyStep(const ControllerParams<S>& params, const Vec3<double>& target, double duration,
                  double coupling_scale = 1.0, double motor_tau = 0.0) {
  PreGMEController<S> ctrl(params);
  RigidBody body;
  body.coupling_scale = coupling_scale;
  body.motor_tau = motor_tau;
  body.p = Vec3<double>(0, 0, -1.5);
  Setpoint<S> sp;
  sp.p_W = body.p.cast<S>();
  auto state = [&]() {
    VehicleState<S> x;
    x.p_W = body.p.cast<S>();
    x.v_W = body.v.cast<S>();
    x.q_WB = body.q.cast<S>();
    x.omega_B = body.w.cast<S>();
    return x;
  };
  EXPECT_TRUE(ctrl.reset(state(), sp));
  LoopStats st;
  double t = 0, sq = 0, sq_w = 0;
  int n_sq = 0;
  long last_pos_tick = 0;
  bool stepped = false;
  AllocationResult<S> cmd = ctrl.lastCommand();
  while (t < kHoverS + duration - 1e-9) {
    for (int k = 0; k < 4; ++k) {
      body.lag(kPhysDt, double(cmd.thrust), cmd.torque.template cast<double>());
      body.step(t + k * kPhysDt, kPhysDt, body.T_act, body.tau_act);
    }
    t += kAttDt;
    if (!stepped && t >= kHoverS - 1e-9) {
      stepped = true;
      sp.p_W = target.cast<S>();
      ctrl.restartManoeuvre(state(), sp);
    }
    const long pos_tick = std::lround(std::floor(t * 100.0 + 1e-9));
    cmd = ctrl.update(state(), sp, S(kAttDt), pos_tick != last_pos_tick);
    last_pos_tick = pos_tick;
    const auto& d = ctrl.diagnostics();
    st.all_finite = st.all_finite && cmd.rotor_thrust.allFinite();
    const Vec3<double> err = body.p - sp.p_W.template cast<double>();
    for (int i = 0; i < 3; ++i) {
      st.worst_envelope_ratio_p = std::fmax(st.worst_envelope_ratio_p, std::fabs(err(i)) / double(d.rho_p(i)));
      st.worst_envelope_ratio_q =
          std::fmax(st.worst_envelope_ratio_q, std::fabs(double(d.q_err(i + 1))) / double(d.rho_q(i)));
    }
    const double deviation = (err - d.beta_p.template cast<double>()).cwiseAbs().maxCoeff();
    st.worst_deviation_p = std::fmax(st.worst_deviation_p, deviation);
    if (t > kHoverS + 2.0) st.late_deviation_p = std::fmax(st.late_deviation_p, deviation);
    if (t > kHoverS + duration / 2) {
      sq += (d.delta_hat_v.template cast<double>() - body.deltaV(t)).squaredNorm() / 3;
      sq_w += (d.delta_hat_w.template cast<double>() - body.deltaW(t)).squaredNorm() / 3;
      ++n_sq;
    }
    st.positions.push_back(body.p);
    const Vec3<double> Tv = d.T_vec.template cast<double>();
    st.worst_tilt = std::fmax(st.worst_tilt, std::atan2(std::hypot(Tv(0), Tv(1)), Tv(2)));
    st.flags_seen |= ctrl.status().flags;
  }
  st.final_error = (body.p - target).norm();
  st.eso_v_rms = std::sqrt(sq / n_sq);
  st.eso_w_rms = std::sqrt(sq_w / n_sq);
  if (kDebug) {
    std::printf("envelope ratio p %.3f q %.3f, deviation worst %.4f late %.4f, final %.4f, eso_v rms %.3f "
                "eso_w rms %.3f, tilt %.3f, flags %x\n",
                st.worst_envelope_ratio_p, st.worst_envelope_ratio_q, st.worst_deviation_p,
                st.late_deviation_p, st.final_error, st.eso_v_rms, st.eso_w_rms, st.worst_tilt, st.flags_seen);
  }
  return st;
}

const Vec3<double> kTarget(0.3, -0.3, -1.8);  // a 0.3 m step on each axis (NED)

TEST(Controller, HoverAtZeroYawGivesIdentityAttitudeZeroTorqueAndWeightThrust) {
  PreGMEController<double> ctrl(paperParams<double>(false));
  VehicleState<double> x;
  x.p_W = Vec3<double>(1, 2, -3);
  Setpoint<double> sp;
  sp.p_W = x.p_W;
  ASSERT_TRUE(ctrl.reset(x, sp));
  const auto& r = ctrl.update(x, sp, kAttDt, true);
  EXPECT_EQ(ctrl.status().flags, 0u);
  EXPECT_LT((ctrl.diagnostics().R_d - Mat3<double>::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(r.torque.norm(), 1e-9);
  EXPECT_NEAR(r.thrust, kMass * kG, 1e-9);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.rotor_thrust(i), kMass * kG / 4, 1e-9);
}

TEST(Controller, StaysInsideBothEnvelopesUnderCouplingWhenTheConditionsHold) {
  // The tuned observers pass the checker for this 0.3 m step (pregme check-params --preset tuned
  // --initial-error -0.3 0.3 0.3); the coupling here is within its default bounds.
  const LoopStats s = flyStep(paperParams<double>(true), kTarget, 8.0);
  EXPECT_TRUE(s.all_finite);
  EXPECT_LT(s.worst_envelope_ratio_p, 1.0);
  EXPECT_LT(s.worst_envelope_ratio_q, 1.0);
  EXPECT_LT(s.final_error, 0.05);
  // The coupling's own RMS is sqrt((0.8² + 0.6² + 0.5²)/6) = 0.456 m/s² (sinusoids, mean removed);
  // a first-order observer at 6.7 rad/s leaves about 55 % of a 0.7 Hz sinusoid.
  EXPECT_LT(s.eso_v_rms, 0.65 * 0.456);
}

TEST(Controller, WithoutEsoCompensationTheCouplingPushesTheErrorOutOfTheEnvelope) {
  ControllerParams<double> p = paperParams<double>(true);
  const LoopStats with = flyStep(p, kTarget, 8.0);
  p.eso_compensation = false;  // Baseline II
  const LoopStats without = flyStep(p, kTarget, 8.0);
  EXPECT_GT(without.worst_envelope_ratio_p, 1.0);
  EXPECT_GT(without.late_deviation_p, 3.0 * with.late_deviation_p);
}

TEST(Controller, WithoutThePresetTrajectoryTheErrorNoLongerFollowsBeta) {
  ControllerParams<double> p = paperParams<double>(true);
  const LoopStats with = flyStep(p, kTarget, 4.0, 0.0);
  p.preset_trajectory = false;  // Baseline III: β ≡ 0, the error starts far from its "trajectory"
  const LoopStats without = flyStep(p, kTarget, 4.0, 0.0);
  EXPECT_LT(with.worst_deviation_p, 0.05);  // the cascade's lag behind the step in β''
  EXPECT_GT(without.worst_deviation_p, 0.2);
}

TEST(Controller, FloatAndDoubleAgree) {
  // Same closed loop, the controller in float vs double: positions agree within 10 µm
  // (measured: 6.5e-8 m over 6 s with the step and the coupling; PREGME_TEST_DEBUG=1 prints it).
  const LoopStats d = flyStep(paperParams<double>(true), kTarget, 5.0);
  const LoopStats f = flyStep(paperParams<float>(true), kTarget, 5.0);
  ASSERT_EQ(d.positions.size(), f.positions.size());
  double worst = 0;
  for (size_t i = 0; i < d.positions.size(); ++i) worst = std::fmax(worst, (d.positions[i] - f.positions[i]).norm());
  if (kDebug) std::printf("float vs double: largest position difference %.3g m\n", worst);
  EXPECT_LT(worst, 1e-5);
}

TEST(Controller, TheLinearObserverGainIsASwitchNotACopy) {
  ControllerParams<double> p = paperParams<double>(false);
  p.gain = ObserverGain::kLinear;
  PreGMEController<double> ctrl(p);
  EXPECT_NEAR(ctrl.positionEso().smallErrorBandwidth()(0), 0.1 / (0.5 * 0.5), 1e-12);
  EXPECT_NEAR(ctrl.attitudeEso().smallErrorBandwidth()(0), 1.0 / (0.25 * 0.5), 1e-12);
}

template <typename S>
class ControllerInputTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ControllerInputTest, Scalars);

TYPED_TEST(ControllerInputTest, NonFiniteInputIsFlaggedAndTheLastCommandHeld) {
  using S = TypeParam;
  PreGMEController<S> ctrl(paperParams<S>(false));
  VehicleState<S> x;
  Setpoint<S> sp;
  sp.p_W = Vec3<S>(S(0.1), S(0), S(0));
  // Before reset: flagged, hover command.
  auto r = ctrl.update(x, sp, S(kAttDt), true);
  EXPECT_TRUE(ctrl.status().flags & kNotReset);
  EXPECT_TRUE(r.rotor_thrust.allFinite());
  ASSERT_TRUE(ctrl.reset(x, sp));
  const AllocationResult<S> good = ctrl.update(x, sp, S(kAttDt), true);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  auto expectHeld = [&](const AllocationResult<S>& out) {
    EXPECT_TRUE(ctrl.status().flags & kInvalidInput);
    EXPECT_TRUE(out.rotor_thrust.allFinite());
    EXPECT_EQ(out.rotor_thrust, good.rotor_thrust);
  };
  VehicleState<S> bad = x;
  bad.p_W(1) = nan;
  expectHeld(ctrl.update(bad, sp, S(kAttDt), true));
  bad = x;
  bad.omega_B(2) = inf;
  expectHeld(ctrl.update(bad, sp, S(kAttDt), true));
  bad = x;
  bad.q_WB.setZero();
  expectHeld(ctrl.update(bad, sp, S(kAttDt), true));
  Setpoint<S> bad_sp = sp;
  bad_sp.a_W(0) = nan;
  expectHeld(ctrl.update(x, bad_sp, S(kAttDt), true));
  bad_sp = sp;
  bad_sp.yaw = inf;
  expectHeld(ctrl.update(x, bad_sp, S(kAttDt), true));
  expectHeld(ctrl.update(x, sp, S(0), true));
  expectHeld(ctrl.update(x, sp, nan, false));
  EXPECT_EQ(ctrl.status().invalid_count, 7u);
  // And it recovers on the next valid input.
  ctrl.update(x, sp, S(kAttDt), true);
  EXPECT_EQ(ctrl.status().flags & kInvalidInput, 0u);
}

TEST(Controller, InvalidParametersAreFlaggedAndGiveTheHoverCommand) {
  for (int which = 0; which < 5; ++which) {
    ControllerParams<double> p = paperParams<double>(false);
    if (which == 0) p.position.K(1) = 0;
    if (which == 1) p.attitude.eps(0) = 1.0;
    if (which == 2) p.position.alpha(2) = -0.1;
    if (which == 3) p.attitude.envelope.rho0(0) = 0.01;  // below rho_inf
    if (which == 4) p.mass = 0;
    PreGMEController<double> ctrl(p);
    EXPECT_FALSE(ctrl.paramsOk()) << which;
    VehicleState<double> x;
    Setpoint<double> sp;
    EXPECT_FALSE(ctrl.reset(x, sp));
    const auto& r = ctrl.update(x, sp, kAttDt, true);
    EXPECT_TRUE(ctrl.status().flags & kInvalidParams);
    EXPECT_TRUE(r.rotor_thrust.allFinite());
  }
}

TEST(Controller, FlagsAnInitialErrorOutsideTheEnvelope) {
  PreGMEController<double> ctrl(paperParams<double>(false));
  VehicleState<double> x;
  Setpoint<double> sp;
  sp.p_W = Vec3<double>(3.5, 0, 0);  // |ξ̃(0)| = 3.5 m > ρ0 = 3 m
  ASSERT_TRUE(ctrl.reset(x, sp));
  EXPECT_TRUE(ctrl.status().flags & kEnvelopeTooSmall);
}

TEST(Controller, ZeroThrustVectorIsFlaggedAndTheCommandStaysFinite) {
  // A setpoint acceleration of exactly g n cancels gravity: T_vec = 0 at zero error.
  ControllerParams<double> p = paperParams<double>(false);
  p.saturation_limits = false;  // with them, the thrust floor keeps T_vec away from zero (below)
  PreGMEController<double> ctrl(p);
  VehicleState<double> x;
  Setpoint<double> sp;
  ASSERT_TRUE(ctrl.reset(x, sp));
  sp.a_W = Vec3<double>(0, 0, kG);
  const auto& r = ctrl.update(x, sp, kAttDt, true);
  EXPECT_TRUE(ctrl.status().flags & kZeroThrustVector);
  EXPECT_TRUE(r.rotor_thrust.allFinite());
  EXPECT_NEAR(r.thrust, 0.0, 1e-9);
}

TEST(Controller, WithTheSaturationLimitsAFreeFallDemandStaysAtTheThrustFloor) {
  PreGMEController<double> ctrl(paperParams<double>(false));
  VehicleState<double> x;
  Setpoint<double> sp;
  ASSERT_TRUE(ctrl.reset(x, sp));
  sp.a_W = Vec3<double>(0.3, 0, kG + 2.0);  // asks for more than free fall, and a little sideways
  ctrl.update(x, sp, kAttDt, true);
  EXPECT_TRUE(ctrl.status().flags & kThrustLimited);
  EXPECT_FALSE(ctrl.status().flags & kZeroThrustVector);
  const auto& d = ctrl.diagnostics();
  EXPECT_NEAR(d.T_vec(2), 0.05 * 4 * paper_vehicle::kThrustMax, 1e-9);
  EXPECT_LT(d.T_vec_demand(2), 0.0);
}

// The paper's setpoint step (0.8 m on each axis, from rest) with a 50 ms motor lag, ideal sensing.
const Vec3<double> kPaperStep(0.8, -0.8, -0.7);

TEST(Controller, ThePapersStepKeepsTheTiltLimitAndBothEnvelopesWithTheFeasibleRate) {
  for (bool tuned : {false, true}) {
    ControllerParams<double> p = paperParams<double>(tuned);
    p.motor_time_constant = 0.025;
    const LoopStats s = flyStep(p, kPaperStep, 6.0, 0.0, 0.025);
    EXPECT_TRUE(s.all_finite);
    EXPECT_LE(s.worst_tilt, p.tilt_max + 1e-9);
    EXPECT_LT(s.worst_envelope_ratio_p, 1.0);
    EXPECT_LT(s.worst_envelope_ratio_q, 1.0);
    EXPECT_FALSE(s.flags_seen & kPresetInfeasible);
    EXPECT_LT(s.final_error, 0.05);
  }
}

TEST(Controller, WithA50msLagTheOmegaDFeedForwardIsWhatPushesTheStepOutOfTheAttitudeEnvelope) {
  // Measured, not wanted: on this ideal plant with the paper vehicle's 50 ms motor lag the loop
  // through R_d's numerical derivative into the attitude law overshoots after the step (the
  // discrete-time margins of that path are the extended checker's business); without ω_d it holds.
  ControllerParams<double> p = paperParams<double>(true);
  p.motor_time_constant = 0.05;
  const LoopStats with_wd = flyStep(p, kPaperStep, 6.0, 0.0, 0.05);
  p.omega_d_feedforward = false;
  const LoopStats without_wd = flyStep(p, kPaperStep, 6.0, 0.0, 0.05);
  EXPECT_GT(with_wd.worst_envelope_ratio_q, 1.0);
  EXPECT_LT(without_wd.worst_envelope_ratio_q, 1.0);
  EXPECT_LT(without_wd.worst_envelope_ratio_p, 1.0);
  EXPECT_LE(without_wd.worst_tilt, p.tilt_max + 1e-9);
}

TEST(Controller, WithThePapersFixedRateTheSameStepLeavesTheAttitudeEnvelope) {
  ControllerParams<double> p = paperParams<double>(true);
  p.motor_time_constant = 0.05;
  p.feasible_preset = false;             // the paper's fixed c = 5
  p.restart_attitude_envelope = false;   // and ρ_q not restarted: the landed behaviour
  p.saturation_limits = false;
  const LoopStats s = flyStep(p, kPaperStep, 6.0, 0.0, 0.05);
  EXPECT_GT(s.worst_envelope_ratio_q, 1.0);
  EXPECT_GT(s.worst_tilt, 0.9);  // 52° and more: β''(0) = l(c + l)·0.8 m = 4.8 m/s² per axis
}

TEST(Controller, WithTheMotorModelTheAttitudeObserverSeesTheCouplingNotTheLag) {
  // A plant whose rotors lag 50 ms: an observer fed the commanded torque attributes the lag's
  // effect to the coupling; fed the lagged torque it estimates the coupling itself.
  ControllerParams<double> p = paperParams<double>(true);
  p.motor_time_constant = 0.05;
  const LoopStats with = flyStep(p, kTarget, 6.0, 1.0, 0.05);
  p.eso_motor_model = false;
  const LoopStats without = flyStep(p, kTarget, 6.0, 1.0, 0.05);
  EXPECT_LT(with.eso_w_rms, 0.8 * without.eso_w_rms);
}

TEST(Controller, Q0GuardIsReportedNearAHalfTurn) {
  PreGMEController<double> ctrl(paperParams<double>(false));
  VehicleState<double> x;
  Setpoint<double> sp;
  ASSERT_TRUE(ctrl.reset(x, sp));
  x.q_WB = Vec4<double>(0.02, 1.0, 0.0, 0.0);  // upside down: q̃0 ≈ 0.02 < q0_min
  const auto& r = ctrl.update(x, sp, kAttDt, true);
  EXPECT_TRUE(ctrl.status().flags & kQ0Guard);
  EXPECT_TRUE(r.rotor_thrust.allFinite());
  EXPECT_EQ(ctrl.status().q0_guard_count, 1u);
}

}  // namespace

namespace {

// ω_d and ω_d' come from the R_d history (filtered numerical differentiation, controller.hpp).
// At hover with a yaw setpoint ψ_d(t), R_d = Rz(ψ_d) exactly, so ω_d = [0, 0, ψ_d'] is known.
struct YawDrive {
  double rate = 0, amp = 0, omega = 0;
  double psi(double t) const { return rate * t + amp * std::sin(omega * t); }
  double psiDot(double t) const { return rate + amp * omega * std::cos(omega * t); }
};

std::pair<double, double> omegaDError(const ControllerParams<double>& p, const YawDrive& drive, double t_end,
                                      double shift_s) {
  PreGMEController<double> ctrl(p);
  VehicleState<double> x;
  Setpoint<double> sp;
  ctrl.reset(x, sp);
  double worst = 0, worst_shifted = 0, t = 0;
  long last = 0;
  while (t < t_end) {
    t += kAttDt;
    sp.yaw = drive.psi(t);
    const long tick = std::lround(std::floor(t * 100.0 + 1e-9));
    ctrl.update(x, sp, kAttDt, tick != last);
    last = tick;
    if (t > 1.0) {
      const double est = ctrl.diagnostics().omega_d(2);
      worst = std::fmax(worst, std::fabs(est - drive.psiDot(t)));
      worst_shifted = std::fmax(worst_shifted, std::fabs(est - drive.psiDot(t - shift_s)));
    }
  }
  return {worst, worst_shifted};
}

TEST(Controller, OmegaDFromTheRdHistoryIsExactForAConstantRate) {
  ControllerParams<double> p = paperParams<double>(false);
  const auto e = omegaDError(p, YawDrive{0.5, 0, 0}, 3.0, 0.0);
  EXPECT_LT(e.first, 1e-9);
}

TEST(Controller, OmegaDFromTheRdHistoryLagsByItsFilterAndSampling) {
  // For a 1 Hz yaw oscillation the estimate lags the true ω_d by about τ_f (filter) + Δt_p/2
  // (the difference quotient is centred half a position period back) + Δt_p/2 (held on average
  // half a period between position ticks) = 30 ms: shifting the truth by that lag shrinks the
  // error several times. This is the measured cost of differentiating R_d numerically.
  ControllerParams<double> p = paperParams<double>(false);
  const YawDrive drive{0, 0.2, 2 * M_PI};
  const double lag = p.omega_d_filter_s + 0.01;
  const auto e = omegaDError(p, drive, 4.0, lag);
  const double amplitude = drive.amp * drive.omega;
  if (kDebug) std::printf("omega_d error %.4f, lag-shifted %.4f, amplitude %.4f rad/s\n", e.first, e.second, amplitude);
  EXPECT_GT(e.first, 0.1 * amplitude);   // unshifted: off by ~2π·1 Hz·30 ms ≈ 19 %
  EXPECT_LT(e.first, 0.25 * amplitude);
  EXPECT_LT(e.second, 0.06 * amplitude); // shifted: the hold's ±5 ms jitter remains
}

}  // namespace

namespace {

TEST(Controller, ARejectedResetLeavesTheControllerUnreset) {
  PreGMEController<double> ctrl(paperParams<double>(false));
  VehicleState<double> x;
  Setpoint<double> sp;
  ASSERT_TRUE(ctrl.reset(x, sp));
  VehicleState<double> bad = x;
  bad.v_W(0) = std::nan("");
  EXPECT_FALSE(ctrl.reset(bad, sp));
  ctrl.update(x, sp, kAttDt, true);
  EXPECT_TRUE(ctrl.status().flags & kNotReset);
}

}  // namespace
