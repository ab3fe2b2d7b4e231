// Tests of the quad-X allocation with desaturation (pregme/allocation.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pregme/allocation.hpp"

namespace {

using namespace pregme;

constexpr double kArm = 0.45;         // rotor distance from the centre, m (0.90 m wheelbase)
constexpr double kYawCoeff = 0.016;   // m
constexpr double kFmin = 0.5, kFmax = 40.0;  // N per rotor

template <typename S>
RotorGeometry<S> quadX() {
  RotorGeometry<S> g;
  const S a = S(kArm / std::sqrt(2.0));
  // PX4 order: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right (FRD: x fwd, y right).
  g.pos_B << a, a, S(0), -a, -a, S(0), a, -a, S(0), -a, a, S(0);
  g.spin << S(1), S(1), S(-1), S(-1);
  g.yaw_moment_coeff = S(kYawCoeff);
  g.thrust_min = S(kFmin);
  g.thrust_max = S(kFmax);
  return g;
}

template <typename S>
class AllocationTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(AllocationTest, Scalars);

TYPED_TEST(AllocationTest, HoverSplitsThrustEqually) {
  using S = TypeParam;
  Allocator<S> al;
  ASSERT_TRUE(al.configure(quadX<S>()));
  const auto r = al.allocate(S(80), Vec3<S>::Zero());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.rotor_thrust(i), S(20), S(1e-4));
  EXPECT_FALSE(r.thrust_saturated || r.torque_saturated);
}

TEST(Allocation, TorqueSignsFollowTheFrdConvention) {
  Allocator<double> al;
  ASSERT_TRUE(al.configure(quadX<double>()));
  // +roll (right side down) needs the left rotors (2 rear-left, 3 front-left) to push harder.
  auto r = al.allocate(80, Vec3<double>(1, 0, 0));
  EXPECT_GT(r.rotor_thrust(1), r.rotor_thrust(0));
  EXPECT_GT(r.rotor_thrust(2), r.rotor_thrust(3));
  // +pitch (nose up) needs the front rotors (1, 3).
  r = al.allocate(80, Vec3<double>(0, 1, 0));
  EXPECT_GT(r.rotor_thrust(0), r.rotor_thrust(1));
  EXPECT_GT(r.rotor_thrust(2), r.rotor_thrust(3));
  // +yaw (about down, clockwise from above) comes from the CCW rotors' drag (1, 2).
  r = al.allocate(80, Vec3<double>(0, 0, 0.5));
  EXPECT_GT(r.rotor_thrust(0), r.rotor_thrust(2));
  EXPECT_GT(r.rotor_thrust(1), r.rotor_thrust(3));
}

TEST(Allocation, ReproducesEveryFeasibleRequestExactly) {
  Allocator<double> al;
  ASSERT_TRUE(al.configure(quadX<double>()));
  std::mt19937 gen(1u);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int feasible = 0;
  for (int i = 0; i < 5000; ++i) {
    const double T = 80 + 60 * U(gen);
    const Vec3<double> tau(8 * U(gen), 8 * U(gen), 1.5 * U(gen));
    const Vec4<double> f = al.effectivenessInverse() * (Vec4<double>() << T, tau).finished();
    const auto r = al.allocate(T, tau);
    if ((f.array() >= kFmin).all() && (f.array() <= kFmax).all()) {
      ++feasible;
      EXPECT_NEAR(r.thrust, T, 1e-9);
      EXPECT_LT((r.torque - tau).norm(), 1e-9);
      EXPECT_FALSE(r.thrust_saturated || r.torque_saturated);
    }
    EXPECT_TRUE((r.rotor_thrust.array() >= kFmin - 1e-12).all());
    EXPECT_TRUE((r.rotor_thrust.array() <= kFmax + 1e-12).all());
    // Reported values are what the rotors produce.
    const Vec4<double> achieved = al.effectiveness() * r.rotor_thrust;
    EXPECT_NEAR(achieved(0), r.thrust, 1e-9);
    EXPECT_LT((achieved.tail<3>() - r.torque).norm(), 1e-9);
  }
  EXPECT_GT(feasible, 500);
}

TEST(Allocation, GivesUpCollectiveThrustBeforeAttitude) {
  Allocator<double> al;
  ASSERT_TRUE(al.configure(quadX<double>()));
  const Vec3<double> tau(3.0, -2.0, 0.2);
  const auto r = al.allocate(155.0, tau);  // near 4 × f_max: no room for the torque at this thrust
  EXPECT_TRUE(r.thrust_saturated);
  EXPECT_FALSE(r.torque_saturated);
  EXPECT_LT((r.torque - tau).norm(), 1e-9);
  EXPECT_LT(r.thrust, 155.0);
  EXPECT_NEAR(r.rotor_thrust.maxCoeff(), kFmax, 1e-9);
}

TEST(Allocation, GivesUpYawBeforeRollAndPitch) {
  Allocator<double> al;
  ASSERT_TRUE(al.configure(quadX<double>()));
  const Vec3<double> tau(4.0, 3.0, 5.0);  // yaw far beyond the drag authority
  const auto r = al.allocate(80.0, tau);
  EXPECT_TRUE(r.torque_saturated);
  EXPECT_NEAR(r.torque(0), 4.0, 1e-9);
  EXPECT_NEAR(r.torque(1), 3.0, 1e-9);
  EXPECT_GT(r.torque(2), 0.0);
  EXPECT_LT(r.torque(2), 5.0);
  // The yaw kept is the largest feasible: the rotor span is used up.
  EXPECT_NEAR(r.rotor_thrust.maxCoeff() - r.rotor_thrust.minCoeff(), kFmax - kFmin, 1e-9);
}

TEST(Allocation, ScalesRollAndPitchTogetherKeepingTheirDirection) {
  Allocator<double> al;
  ASSERT_TRUE(al.configure(quadX<double>()));
  const Vec3<double> tau(40.0, -30.0, 1.0);
  const auto r = al.allocate(80.0, tau);
  EXPECT_TRUE(r.torque_saturated);
  EXPECT_NEAR(r.torque(0) / r.torque(1), 40.0 / -30.0, 1e-9);
  EXPECT_NEAR(r.torque(2), 0.0, 1e-9);
  EXPECT_LT(r.torque.head<2>().norm(), tau.head<2>().norm());
}

TEST(Allocation, RejectsASingularGeometryAndBadLimits) {
  Allocator<double> al;
  auto g = quadX<double>();
  g.pos_B.setZero();
  EXPECT_FALSE(al.configure(g));
  g = quadX<double>();
  g.thrust_max = g.thrust_min;
  EXPECT_FALSE(al.configure(g));
}

}  // namespace
