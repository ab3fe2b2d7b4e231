// Every controller for N = 6 and N = 8 rotors (issue 22): hover on a hexa-X / octo-X ring, the
// commanded wrench B f equal to the controller's request inside the attainable set, attitude before
// thrust outside it, a layout without independent roll, pitch, yaw and thrust refused. The N = 4
// bits are pinned by the golden tests (tests/test_core_golden.py) and the frozen quad allocator.
#include <gtest/gtest.h>

#include <cmath>

#include "pregme/controller.hpp"
#include "pregme/flight/controller.hpp"
#include "pregme/indi.hpp"
#include "pregme/px4/cascade.hpp"
#include "pregme/px4/mixer.hpp"

namespace {

using namespace pregme;
constexpr double kMass = 4.0, kG = 9.81, kRadius = 0.3, kKm = 0.016;

/// N rotors on a ring (rotor i at 180°/N + 360° i/N from the nose, CCW/CW alternating), per-rotor
/// maximum at `hover_share` of hover... i.e. hover at hover_share of the maximum.
template <int N>
RotorGeometry<double, N> ring(double hover_share = 0.5) {
  RotorGeometry<double, N> g;
  for (int i = 0; i < N; ++i) {
    const double phi = M_PI / N + 2.0 * M_PI * i / N;
    g.pos_B(i, 0) = kRadius * std::cos(phi);
    g.pos_B(i, 1) = kRadius * std::sin(phi);
    g.pos_B(i, 2) = -0.02;
    g.spin(i) = (i % 2 == 0) ? 1.0 : -1.0;
  }
  g.yaw_moment_coeff = kKm;
  g.thrust_min = 0.0;
  g.thrust_max = kMass * kG / (N * hover_share);
  return g;
}

/// The allocation's 4×N effectiveness, rows T, τx, τy, τz (allocation.hpp), built independently.
template <int N>
Eigen::Matrix<double, 4, N> effectiveness(const RotorGeometry<double, N>& g) {
  Eigen::Matrix<double, 4, N> B;
  for (int i = 0; i < N; ++i) B.col(i) << 1.0, -g.pos_B(i, 1), g.pos_B(i, 0), g.spin(i) * g.yaw_moment_coeff;
  return B;
}

template <int N>
ControllerParams<double, N> pregmeParams(double hover_share = 0.5) {
  ControllerParams<double, N> p;
  p.mass = kMass;
  p.gravity = kG;
  p.inertia = Eigen::Vector3d(0.1, 0.1, 0.18).asDiagonal();
  p.rotors = ring<N>(hover_share);
  return p;
}

VehicleState<double> hoverState(double roll = 0.0, double yaw = 0.0) {
  VehicleState<double> x;
  x.p_W = Eigen::Vector3d(0, 0, -1);
  // q = q_yaw ⊗ q_roll, scalar-first
  const double cr = std::cos(roll / 2), sr = std::sin(roll / 2), cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  x.q_WB = Eigen::Vector4d(cy * cr, cy * sr, sy * sr, sy * cr);
  return x;
}

Setpoint<double> hoverSetpoint() {
  Setpoint<double> sp;
  sp.p_W = Eigen::Vector3d(0, 0, -1);
  return sp;
}

template <typename T>
class MultirotorTest : public ::testing::Test {};
template <int N>
struct Rotors {
  static constexpr int value = N;
};
using RotorCounts = ::testing::Types<Rotors<6>, Rotors<8>>;
TYPED_TEST_SUITE(MultirotorTest, RotorCounts);

TYPED_TEST(MultirotorTest, PreGMEHoversWithEqualSharesAndAllocatesItsRequestExactly) {
  constexpr int N = TypeParam::value;
  PreGMEController<double, N> c(pregmeParams<N>());
  ASSERT_TRUE(c.paramsOk());
  ASSERT_TRUE(c.reset(hoverState(), hoverSetpoint()));
  const auto& a = c.update(hoverState(), hoverSetpoint(), 0.004, true);
  for (int i = 0; i < N; ++i) EXPECT_NEAR(a.rotor_thrust(i), kMass * kG / N, 1e-9);
  // A small attitude error: inside the attainable set, B f is exactly the request (T, τ).
  const auto& b = c.update(hoverState(0.05, 0.02), hoverSetpoint(), 0.004, true);
  const auto& d = c.diagnostics();
  ASSERT_FALSE(c.status().flags & (kThrustSaturated | kTorqueSaturated));
  const Eigen::Vector4d w = effectiveness<N>(ring<N>()) * b.rotor_thrust;
  EXPECT_NEAR(w(0), d.thrust_cmd, 1e-9 * d.thrust_cmd);
  EXPECT_TRUE(w.tail<3>().isApprox(d.torque_cmd, 1e-9));
  EXPECT_GT(d.torque_cmd.norm(), 1e-3);  // the test asks for torque
  EXPECT_NEAR(b.thrust, w(0), 1e-12);
}

TYPED_TEST(MultirotorTest, PreGMEKeepsAttitudeBeforeThrustOutsideTheAttainableSet) {
  constexpr int N = TypeParam::value;
  // Hover at 88 % of the rotors' maximum and a heavy frame (10× the inertia): a tilted start asks
  // for more torque than fits on top of the collective (~0.9 Σ f_max).
  auto p = pregmeParams<N>(0.88);
  p.inertia *= 10.0;
  PreGMEController<double, N> c(p);
  ASSERT_TRUE(c.reset(hoverState(0.3), hoverSetpoint()));
  const auto& a = c.update(hoverState(0.3), hoverSetpoint(), 0.004, true);
  const auto& d = c.diagnostics();
  ASSERT_TRUE(c.status().flags & kThrustSaturated);
  ASSERT_FALSE(c.status().flags & kTorqueSaturated);
  EXPECT_LT(a.thrust, d.thrust_cmd - 1e-6);                    // thrust given up ...
  EXPECT_TRUE(a.torque.isApprox(d.torque_cmd, 1e-9));          // ... the torque kept exactly
  EXPECT_GT(d.torque_cmd.norm(), 0.1);
  const double fmax = ring<N>(0.88).thrust_max;
  for (int i = 0; i < N; ++i) EXPECT_LE(a.rotor_thrust(i), fmax + 1e-12);
}

template <int N>
IndiParams<double, N> indiParams(double hover_share = 0.5) {
  IndiParams<double, N> p;
  const auto g = ring<N>(hover_share);
  p.mass = kMass;
  p.gravity = kG;
  p.inertia = Eigen::Vector3d(0.1, 0.1, 0.18).asDiagonal();
  p.rotor_pos = g.pos_B;
  p.rotor_spin = g.spin;
  p.yaw_moment_coeff = kKm;
  p.thrust_max = g.thrust_max;
  p.motor_time_constant = 0.03;
  return p;
}

IndiInput<double> indiHover(double yaw = 0.0) {
  IndiInput<double> in;
  const auto x = hoverState(0.0, yaw);
  in.pos = x.p_W;
  in.q = x.q_WB;
  in.accel = Eigen::Vector3d(0, 0, -kG);
  in.pos_sp = x.p_W;
  return in;
}

TYPED_TEST(MultirotorTest, IndiHoversAndItsEffectivenessMatchesTheGeometry) {
  constexpr int N = TypeParam::value;
  Indi<double, N> c(indiParams<N>());
  ASSERT_TRUE(c.effectivenessOk());
  const auto g = ring<N>();
  const Eigen::Matrix<double, 4, N> B = effectiveness<N>(g);
  // INDI's rows are (τx, τy, τz, T): allocation's rows 1, 2, 3, 0.
  for (int i = 0; i < N; ++i) {
    EXPECT_NEAR(c.effectiveness()(0, i), B(1, i), 1e-15);
    EXPECT_NEAR(c.effectiveness()(1, i), B(2, i), 1e-15);
    EXPECT_NEAR(c.effectiveness()(2, i), B(3, i), 1e-15);
    EXPECT_EQ(c.effectiveness()(3, i), 1.0);
  }
  c.reset(indiHover(), VecN<double, N>::Constant(kMass * kG / N));
  const auto& s = c.update(indiHover(), 0.002);
  EXPECT_FALSE(s.input_invalid);
  for (int i = 0; i < N; ++i) EXPECT_NEAR(s.rotor_thrust(i), kMass * kG / N, 1e-9);
  EXPECT_NEAR(s.thrust, kMass * kG, 1e-9);
  EXPECT_LT(s.torque.norm(), 1e-9);
}

TYPED_TEST(MultirotorTest, IndiGivesUpYawFirstAndKeepsRollAndPitch) {
  constexpr int N = TypeParam::value;
  Indi<double, N> c(indiParams<N>(0.97));  // hover close to the maximum: no room for a large yaw step
  c.reset(indiHover(1.0), VecN<double, N>::Constant(kMass * kG / N));
  const auto& s = c.update(indiHover(1.0), 0.002);  // 1 rad from the yaw setpoint 0
  EXPECT_LT(s.yaw_scale, 1.0);
  EXPECT_TRUE(s.saturated);
  EXPECT_LT(std::abs(s.torque(0)) + std::abs(s.torque(1)), 1e-9);  // level: no roll/pitch asked or made
  EXPECT_LT(s.torque(2), 0.0);                                     // yaw back towards 0, reduced
  for (int i = 0; i < N; ++i) EXPECT_LE(s.rotor_thrust(i), indiParams<N>(0.97).thrust_max + 1e-12);
}

template <int N>
Eigen::Matrix<double, 4, N> mixerRows(const RotorGeometry<double, N>& g) {
  Eigen::Matrix<double, 4, N> A;  // roll, pitch, yaw, thrust (mixer.hpp)
  for (int i = 0; i < N; ++i) A.col(i) << -g.pos_B(i, 1), g.pos_B(i, 0), 0.05 * g.spin(i), 1.0;
  return A;
}

TYPED_TEST(MultirotorTest, Px4MixerCommandsOneAxisAtATimeAndGivesUpThrustBeforeAttitude) {
  constexpr int N = TypeParam::value;
  const auto g = ring<N>();
  px4::MixerScales<double, N> sc;
  ASSERT_TRUE((px4::multirotorScales<double, N>(g.pos_B, g.spin, sc)));
  px4::MultirotorMixer<double, N> m(sc);
  const Eigen::Matrix<double, 4, N> A = mixerRows<N>(g);
  // Inside the range: a roll command moves roll only, the collective stays.
  const Eigen::Matrix<double, N, 1> o = m.mix(0.1, 0.0, 0.0, 0.5);
  const Eigen::Vector4d w = A * o, w0 = A * Eigen::Matrix<double, N, 1>::Constant(0.5);
  EXPECT_GT(w(0), 1e-3);
  EXPECT_NEAR(w(1), 0.0, 1e-12);
  EXPECT_NEAR(w(2), 0.0, 1e-12);
  EXPECT_NEAR(w(3), w0(3), 1e-12);
  // Near full thrust: roll is kept, thrust reduced (airmode 0: reduce only).
  const Eigen::Matrix<double, N, 1> o2 = m.mix(0.5, 0.0, 0.0, 0.95);
  const Eigen::Vector4d w2 = A * o2;
  EXPECT_LT(w2(3), 0.95 * N - 1e-6);
  EXPECT_LE(o2.maxCoeff(), 1.0);
  EXPECT_NEAR(w2(0), (A * m.mix(0.5, 0.0, 0.0, 0.5))(0), 1e-9);  // the same roll as with room
  EXPECT_NEAR(w2(1), 0.0, 1e-12);
}

TYPED_TEST(MultirotorTest, Px4CascadeAndFlightHoverWithEqualMotors) {
  constexpr int N = TypeParam::value;
  const auto g = ring<N>();
  px4::CascadeParams<double, N> p;
  p.rotor_pos = g.pos_B;
  p.rotor_spin = g.spin;
  px4::Cascade<double, N> c;
  ASSERT_TRUE(c.setParams(p));
  px4::CascadeInput<double> in;
  in.pos = in.pos_sp = Eigen::Vector3d(0, 0, -1);
  c.reset(in);
  const auto& s = c.update(in, 0.001);
  for (int i = 1; i < N; ++i) EXPECT_NEAR(s.motors(i), s.motors(0), 1e-9);
  EXPECT_GT(s.motors(0), 0.0);

  flight::FlightParams<double, N> fp;
  fp.rotor_pos = g.pos_B;
  fp.rotor_spin = g.spin;
  flight::FlightController<double, N> f;
  ASSERT_TRUE(f.configure(fp));
  flight::FlightState<double> x;
  x.p_W = Eigen::Vector3d(0, 0, -1);
  flight::FlightSetpoint<double> sp;
  sp.p_W = x.p_W;
  ASSERT_TRUE(f.reset(x, sp));
  const auto& o = f.update(x, sp, 0.004, true);
  for (int i = 1; i < N; ++i) EXPECT_NEAR(o.motor(i), o.motor(0), 1e-9);
  EXPECT_NEAR(o.motor(0), fp.thrust.hover, 1e-6);
}

TYPED_TEST(MultirotorTest, EveryControllerRefusesALayoutWithoutIndependentYaw) {
  constexpr int N = TypeParam::value;
  auto g = ring<N>();
  g.spin.setOnes();  // every rotor turns the same way: yaw is tied to thrust
  auto pp = pregmeParams<N>();
  pp.rotors = g;
  PreGMEController<double, N> c(pp);
  EXPECT_FALSE(c.paramsOk());
  EXPECT_EQ(c.allocator().status(), (Allocator<double, N>::Status::kRankDeficient));
  EXPECT_TRUE(c.status().flags & kInvalidParams);
  for (int i = 0; i < N; ++i) EXPECT_TRUE(std::isfinite(c.lastCommand().rotor_thrust(i)));

  auto ip = indiParams<N>();
  ip.rotor_spin = g.spin;
  Indi<double, N> indi;
  EXPECT_FALSE(indi.setParams(ip));
  indi.reset(indiHover(), VecN<double, N>::Constant(1.0));
  const auto& s = indi.update(indiHover(), 0.002);
  EXPECT_TRUE(s.input_invalid);  // holds, never a NaN
  EXPECT_TRUE(s.rotor_thrust.allFinite());

  px4::CascadeParams<double, N> cp;
  cp.rotor_pos = g.pos_B;
  cp.rotor_spin = g.spin;
  px4::Cascade<double, N> px;
  EXPECT_FALSE(px.setParams(cp));
  EXPECT_FALSE(px.ok());

  flight::FlightParams<double, N> fp;
  fp.rotor_pos = g.pos_B;
  fp.rotor_spin = g.spin;
  flight::FlightController<double, N> f;
  EXPECT_FALSE(f.configure(fp));
  EXPECT_FALSE(f.layoutOk());
}

TEST(Px4MixerScales, AQuadXInPx4OrderGetsTheQuadXTableExactlyAQuadPlusItsOwn) {
  // A non-square quad X (0.25 × 0.18 m) in PX4 order: PX4's quad_x table, bit for bit.
  Eigen::Matrix<double, 4, 3> x;
  x << 0.25, 0.18, 0, -0.25, -0.18, 0, 0.25, -0.18, 0, -0.25, 0.18, 0;
  const Eigen::Vector4d spin(1, 1, -1, -1);
  px4::MixerScales<double, 4> sc, table;
  ASSERT_TRUE((px4::multirotorScales<double, 4>(x, spin, sc)));
  EXPECT_EQ(sc.roll, table.roll);
  EXPECT_EQ(sc.pitch, table.pitch);
  EXPECT_EQ(sc.yaw, table.yaw);
  EXPECT_EQ(sc.thrust, table.thrust);
  // A quad + (front, rear, right, left): the front and rear rotors make no roll.
  Eigen::Matrix<double, 4, 3> plus;
  plus << 0.25, 0, 0, -0.25, 0, 0, 0, 0.25, 0, 0, -0.25, 0;
  ASSERT_TRUE((px4::multirotorScales<double, 4>(plus, spin, sc)));
  EXPECT_NEAR(sc.roll(0), 0.0, 1e-15);
  EXPECT_NEAR(sc.roll(1), 0.0, 1e-15);
  EXPECT_NEAR(sc.pitch(0), -sc.pitch(1), 1e-15);
  EXPECT_GT(sc.pitch(0), 0.0);
  EXPECT_LT(sc.roll(2), 0.0);  // the right rotor pushing harder rolls left: negative roll scale
}

}  // namespace
