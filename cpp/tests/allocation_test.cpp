// Tests of the N-rotor allocation with desaturation (pregme/allocation.hpp): quad-X in detail,
// then hexa-X and octo-X (N = 6, 8), and the N = 4 instance against the frozen quad allocator.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "allocation_quad_frozen.hpp"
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
  EXPECT_EQ(al.status(), Allocator<double>::Status::kRankDeficient);
  g = quadX<double>();
  g.thrust_max = g.thrust_min;
  EXPECT_FALSE(al.configure(g));
  EXPECT_EQ(al.status(), Allocator<double>::Status::kBadLimits);
  g = quadX<double>();
  g.pos_B(2, 1) = std::nan("");
  EXPECT_FALSE(al.configure(g));
  EXPECT_EQ(al.status(), Allocator<double>::Status::kNonFinite);
}

// ---- N = 4: the same bits as the quad allocator before the generalisation -----------------

template <typename S>
void expectSameBitsAsFrozenQuad() {
  Allocator<S> now;
  frozen::Allocator<S> before;
  const auto g = quadX<S>();
  frozen::RotorGeometry<S> g0;
  g0.pos_B = g.pos_B;
  g0.spin = g.spin;
  g0.yaw_moment_coeff = g.yaw_moment_coeff;
  g0.thrust_min = g.thrust_min;
  g0.thrust_max = g.thrust_max;
  ASSERT_TRUE(now.configure(g));
  ASSERT_TRUE(before.configure(g0));
  std::mt19937 gen(7u);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < 20000; ++i) {  // inside, at and far beyond the limits
    const S T = S(80 + 90 * U(gen));
    const Vec3<S> tau(S(30 * U(gen)), S(30 * U(gen)), S(4 * U(gen)));
    const auto a = now.allocate(T, tau);
    const auto b = before.allocate(T, tau);
    ASSERT_EQ(std::memcmp(a.rotor_thrust.data(), b.rotor_thrust.data(), sizeof(S) * 4), 0) << i;
    ASSERT_EQ(std::memcmp(&a.thrust, &b.thrust, sizeof(S)), 0) << i;
    ASSERT_EQ(std::memcmp(a.torque.data(), b.torque.data(), sizeof(S) * 3), 0) << i;
    ASSERT_EQ(a.thrust_saturated, b.thrust_saturated) << i;
    ASSERT_EQ(a.torque_saturated, b.torque_saturated) << i;
  }
}

TEST(Allocation, QuadInstanceGivesTheFrozenQuadAllocatorsBitsInDouble) {
  expectSameBitsAsFrozenQuad<double>();
}

TEST(Allocation, QuadInstanceGivesTheFrozenQuadAllocatorsBitsInFloat) {
  expectSameBitsAsFrozenQuad<float>();
}

// ---- N = 6, 8: hexa-X and octo-X ------------------------------------------------------------

// A symmetric N-rotor "X" layout: rotor k at azimuth (k + 1/2)·360°/N from the nose, spins
// alternating (CCW first). Any rotor order works; this one keeps the geometry readable.
template <int N>
RotorGeometry<double, N> ringX() {
  RotorGeometry<double, N> g;
  for (int k = 0; k < N; ++k) {
    const double az = (k + 0.5) * 2.0 * M_PI / N;
    g.pos_B(k, 0) = kArm * std::cos(az);
    g.pos_B(k, 1) = kArm * std::sin(az);
    g.pos_B(k, 2) = 0.0;
    g.spin(k) = (k % 2 == 0) ? 1.0 : -1.0;
  }
  g.yaw_moment_coeff = kYawCoeff;
  g.thrust_min = kFmin;
  g.thrust_max = kFmax;
  return g;
}

template <typename Rotors>
class RingAllocationTest : public ::testing::Test {};
template <int N>
struct Rotors {
  static constexpr int value = N;
};
using RotorCounts = ::testing::Types<Rotors<6>, Rotors<8>>;
TYPED_TEST_SUITE(RingAllocationTest, RotorCounts);

TYPED_TEST(RingAllocationTest, HoverSplitsThrustEqually) {
  constexpr int N = TypeParam::value;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  const auto r = al.allocate(20.0 * N, Vec3<double>::Zero());
  for (int i = 0; i < N; ++i) EXPECT_NEAR(r.rotor_thrust(i), 20.0, 1e-9);
  EXPECT_FALSE(r.thrust_saturated || r.torque_saturated);
}

TYPED_TEST(RingAllocationTest, TheInverseIsARightInverseOfTheEffectiveness) {
  constexpr int N = TypeParam::value;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  const Mat4<double> I = al.effectiveness() * al.effectivenessInverse();
  EXPECT_LT((I - Mat4<double>::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  // Minimum norm: B⁺ has no component in B's null space (B⁺ = Bᵀ M for some M).
  const auto P = al.effectivenessInverse() * al.effectiveness();  // projector onto B's row space
  EXPECT_LT((P * al.effectivenessInverse() - al.effectivenessInverse()).cwiseAbs().maxCoeff(), 1e-12);
}

// The attainable set of the documented allocation: wrenches whose minimum-norm solution lies
// inside the limits. Each is reproduced exactly; everything else stays inside the limits and
// reports what the rotors make.
TYPED_TEST(RingAllocationTest, ReproducesEveryRequestInsideItsAttainableSetExactly) {
  constexpr int N = TypeParam::value;
  using VecN = Eigen::Matrix<double, N, 1>;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  std::mt19937 gen(3u);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int feasible = 0;
  for (int i = 0; i < 5000; ++i) {
    const double T = 20.0 * N + 15.0 * N * U(gen);
    const Vec3<double> tau(2.0 * N * U(gen), 2.0 * N * U(gen), 0.4 * N * U(gen));
    const VecN f = al.effectivenessInverse() * (Vec4<double>() << T, tau).finished();
    const auto r = al.allocate(T, tau);
    if ((f.array() >= kFmin).all() && (f.array() <= kFmax).all()) {
      ++feasible;
      EXPECT_NEAR(r.thrust, T, 1e-9);
      EXPECT_LT((r.torque - tau).norm(), 1e-9);
      EXPECT_FALSE(r.thrust_saturated || r.torque_saturated);
    }
    EXPECT_TRUE((r.rotor_thrust.array() >= kFmin - 1e-12).all());
    EXPECT_TRUE((r.rotor_thrust.array() <= kFmax + 1e-12).all());
    const Vec4<double> achieved = al.effectiveness() * r.rotor_thrust;
    EXPECT_NEAR(achieved(0), r.thrust, 1e-9);
    EXPECT_LT((achieved.template tail<3>() - r.torque).norm(), 1e-9);
  }
  EXPECT_GT(feasible, 500);
}

TYPED_TEST(RingAllocationTest, GivesUpCollectiveThrustBeforeAttitude) {
  constexpr int N = TypeParam::value;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  const Vec3<double> tau(3.0, -2.0, 0.2);
  const auto r = al.allocate((kFmax - 1.0) * N, tau);  // near N × f_max: no room for the torque
  EXPECT_TRUE(r.thrust_saturated);
  EXPECT_FALSE(r.torque_saturated);
  EXPECT_LT((r.torque - tau).norm(), 1e-9);
  EXPECT_LT(r.thrust, (kFmax - 1.0) * N);
  EXPECT_NEAR(r.rotor_thrust.maxCoeff(), kFmax, 1e-9);
}

TYPED_TEST(RingAllocationTest, GivesUpYawBeforeRollAndPitch) {
  constexpr int N = TypeParam::value;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  const Vec3<double> tau(4.0, 3.0, 2.0 * N);  // yaw far beyond the drag authority
  const auto r = al.allocate(20.0 * N, tau);
  EXPECT_TRUE(r.torque_saturated);
  EXPECT_NEAR(r.torque(0), 4.0, 1e-9);
  EXPECT_NEAR(r.torque(1), 3.0, 1e-9);
  EXPECT_GT(r.torque(2), 0.0);
  EXPECT_LT(r.torque(2), 2.0 * N);
  EXPECT_NEAR(r.rotor_thrust.maxCoeff() - r.rotor_thrust.minCoeff(), kFmax - kFmin, 1e-9);
}

TYPED_TEST(RingAllocationTest, ScalesRollAndPitchTogetherKeepingTheirDirection) {
  constexpr int N = TypeParam::value;
  Allocator<double, N> al;
  ASSERT_TRUE(al.configure(ringX<N>()));
  const Vec3<double> tau(20.0 * N, -15.0 * N, 1.0);
  const auto r = al.allocate(20.0 * N, tau);
  EXPECT_TRUE(r.torque_saturated);
  EXPECT_NEAR(r.torque(0) / r.torque(1), 20.0 / -15.0, 1e-9);
  EXPECT_NEAR(r.torque(2), 0.0, 1e-9);
  EXPECT_LT(r.torque.template head<2>().norm(), tau.template head<2>().norm());
}

// Six rotors on one line (a "flying bar") cannot make pitch: rank 3, refused with the reason.
TEST(Allocation, RefusesALayoutThatCannotMakeEveryAxis) {
  RotorGeometry<double, 6> g = ringX<6>();
  for (int k = 0; k < 6; ++k) {
    g.pos_B(k, 0) = 0.0;
    g.pos_B(k, 1) = -0.5 + 0.2 * k;
  }
  Allocator<double, 6> al;
  EXPECT_FALSE(al.configure(g));
  EXPECT_EQ(al.status(), (Allocator<double, 6>::Status::kRankDeficient));
  // Every spin the same way: no yaw from drag.
  g = ringX<6>();
  g.spin.setOnes();
  EXPECT_FALSE(al.configure(g));
  EXPECT_EQ(al.status(), (Allocator<double, 6>::Status::kRankDeficient));
}

// A coaxial octo (four arms, a CCW rotor above a CW one on each) is rank 4: valid.
TEST(Allocation, AcceptsCoaxialPairs) {
  RotorGeometry<double, 8> g;
  const double a = kArm / std::sqrt(2.0);
  const double xy[4][2] = {{a, a}, {-a, -a}, {a, -a}, {-a, a}};
  for (int k = 0; k < 8; ++k) {
    g.pos_B(k, 0) = xy[k / 2][0];
    g.pos_B(k, 1) = xy[k / 2][1];
    g.pos_B(k, 2) = (k % 2 == 0) ? -0.05 : 0.05;
    g.spin(k) = (k % 2 == 0) ? 1.0 : -1.0;
  }
  g.yaw_moment_coeff = kYawCoeff;
  g.thrust_min = kFmin;
  g.thrust_max = kFmax;
  Allocator<double, 8> al;
  ASSERT_TRUE(al.configure(g));
  const auto r = al.allocate(160.0, Vec3<double>(1.0, -1.0, 0.3));
  EXPECT_NEAR(r.thrust, 160.0, 1e-9);
  EXPECT_LT((r.torque - Vec3<double>(1.0, -1.0, 0.3)).norm(), 1e-9);
}

}  // namespace
