// Regression tests from fuzzing (fuzz/fuzz_controllers.py): finite but extreme input to the
// baselines never becomes a NaN command.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pregme/indi.hpp"

namespace {

using S = double;
using V3 = pregme::Vec3<S>;
using V4 = pregme::Vec4<S>;

constexpr S kMass = 7.926;  // kg
constexpr S kG = 9.81;      // m/s²
constexpr S kDt = 0.002;    // s (500 Hz)

pregme::IndiParams<S> params() {
  pregme::IndiParams<S> p;
  const S a = 0.45 / std::sqrt(2.0);
  p.mass = kMass;
  p.inertia = V3(0.192, 0.189, 0.305).asDiagonal();
  p.rotor_pos << a, a, 0, -a, -a, 0, a, -a, 0, -a, a, 0;
  p.rotor_spin = V4(1, 1, -1, -1);
  p.yaw_moment_coeff = 0.025;
  p.thrust_min = 0.0;
  p.thrust_max = 41.3;
  p.motor_time_constant = 0.05;
  p.gravity = kG;
  return p;
}

pregme::IndiInput<S> hover() {
  pregme::IndiInput<S> in;
  in.pos = V3(0, 0, -2);
  in.pos_sp = in.pos;
  in.accel = V3(0, 0, -kG);
  return in;
}

// The fuzzer's input: a setpoint of DBL_MAX metres (finite) made inf - inf = NaN inside the law.
TEST(RobustBaselines, IndiHoldsItsCommandWhenAFiniteButHugeSetpointOverflows) {
  pregme::Indi<S> c(params());
  c.reset(hover(), V4::Constant(kMass * kG / 4));
  V4 before = V4::Zero();
  for (int k = 0; k < 10; ++k) before = c.update(hover(), kDt).rotor_thrust;
  pregme::IndiInput<S> huge = hover();
  const S big = std::numeric_limits<S>::max();
  huge.pos_sp = V3(big, big, big);
  huge.vel_sp = V3(big, big, big);
  huge.acc_sp = V3(big, big, 2.0);
  const auto& st = c.update(huge, kDt);
  EXPECT_TRUE(st.rotor_thrust.allFinite());
  EXPECT_TRUE(st.input_invalid);
  EXPECT_EQ(st.rotor_thrust, before);
  // And it recovers: the next ordinary input gives an ordinary command.
  const auto& st2 = c.update(hover(), kDt);
  EXPECT_FALSE(st2.input_invalid);
  EXPECT_TRUE(st2.rotor_thrust.allFinite());
  EXPECT_NEAR(st2.rotor_thrust.sum(), kMass * kG, 0.05 * kMass * kG);
}

}  // namespace
