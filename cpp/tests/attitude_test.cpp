// Tests of the rotation helpers (math.hpp) and the attitude error and its kinematics (attitude.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pregme/attitude.hpp"
#include "pregme/math.hpp"

namespace {

using namespace pregme;
using M3 = Mat3<double>;
using V3 = Vec3<double>;
using V4 = Vec4<double>;

// A smooth random rotation trajectory R(t) = exp([θ(t)]x), θ(t) = a + b t + c sin(k t).
struct SmoothRotation {
  V3 a, b, c;
  double k;
  M3 at(double t) const { return rotationFromRotvec<double>(a + b * t + c * std::sin(k * t)); }
  // Body rate (Rᵀ R')^∨ by a central difference (error O(h²)).
  V3 rate(double t, double h = 1e-5) const {
    return vee<double>(M3(at(t).transpose() * (at(t + h) - at(t - h)) / (2 * h)));
  }
  V3 rateDot(double t, double h = 1e-4) const { return (rate(t + h) - rate(t - h)) / (2 * h); }
};

// A unit vector of normally drawn components.
V3 randomAxis(std::mt19937& gen, std::normal_distribution<double>& N) {
  V3 a(N(gen), N(gen), N(gen));
  a.normalize();
  return a;
}

SmoothRotation randomRotation(std::mt19937& gen) {
  std::normal_distribution<double> N(0.0, 1.0);
  SmoothRotation r;
  r.a = V3(N(gen), N(gen), N(gen));
  r.b = 0.7 * V3(N(gen), N(gen), N(gen));
  r.c = 0.5 * V3(N(gen), N(gen), N(gen));
  r.k = 1.0 + std::fabs(N(gen));
  return r;
}

TEST(Math, SkewIsTheCrossProductAndVeeInvertsIt) {
  const V3 v(0.3, -1.2, 2.0), u(-0.7, 0.1, 0.5);
  EXPECT_TRUE((skew(v) * u).isApprox(v.cross(u)));
  EXPECT_TRUE(vee<double>(skew(v)).isApprox(v));
}

TEST(Math, QuaternionFromRotationRoundTripsEverywhereIncludingNearAHalfTurn) {
  std::mt19937 gen(7u);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    const V3 axis = randomAxis(gen, N);
    // Angles all over (0, π], with many within 1e-6 of π, where 1/(4 q0) would fail.
    const double angle = (i % 3 == 0) ? M_PI - 1e-7 * std::fabs(N(gen)) : M_PI * std::fabs(std::sin(N(gen)));
    const M3 R = rotationFromRotvec<double>(angle * axis);
    const V4 q = quatFromRotation(R);
    EXPECT_GE(q(0), 0.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_LT((rotationFromQuat(q) - R).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((rotvecFromRotation(R) - angle * axis).norm() * (angle < M_PI - 1e-3), 1e-9);
  }
}

TEST(Math, QuaternionProductComposesRotations) {
  const V4 a = quatFromRotation<double>(rotationFromRotvec<double>(V3(0.3, -0.2, 1.0)));
  const V4 b = quatFromRotation<double>(rotationFromRotvec<double>(V3(-1.0, 0.4, 0.1)));
  EXPECT_LT((rotationFromQuat<double>(quatMultiply(a, b)) - rotationFromQuat(a) * rotationFromQuat(b))
                .cwiseAbs().maxCoeff(), 1e-12);
  // The Hamilton convention: R(q) maps body to world, and rotating e1 by +90° about z gives e2.
  const V4 qz(std::cos(M_PI / 4), 0, 0, std::sin(M_PI / 4));
  EXPECT_TRUE((rotationFromQuat(qz) * V3::UnitX()).isApprox(V3::UnitY()));
}

TEST(DesiredAttitude, HoverAtZeroYawIsTheIdentity) {
  constexpr double kMass = 7.926, kG = 9.81;
  const auto d = desiredAttitude<double>(V3(0, 0, kMass * kG), 0.0, M3::Identity(), 1e-3);
  EXPECT_LT((d.R_d - M3::Identity()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_DOUBLE_EQ(d.thrust, kMass * kG);
  EXPECT_FALSE(d.zero_thrust || d.heading_singular);
}

TEST(DesiredAttitude, IsARotationWithThrustAxisThirdAndTheRequestedHeading) {
  std::mt19937 gen(11u);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    const V3 T(N(gen), N(gen), 10.0 + 3 * N(gen));
    const double yaw = 3 * N(gen);
    const auto d = desiredAttitude<double>(T, yaw, M3::Identity(), 1e-3);
    EXPECT_LT((d.R_d.transpose() * d.R_d - M3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(d.R_d.determinant(), 1.0, 1e-12);
    EXPECT_TRUE(V3(d.R_d.col(2)).isApprox(T.normalized(), 1e-12));
    // b1 lies in the plane spanned by b3 and a = [cos ψ, sin ψ, 0], on a's side.
    const V3 a(std::cos(yaw), std::sin(yaw), 0);
    EXPECT_NEAR(d.R_d.col(1).dot(a), 0.0, 1e-12);
    EXPECT_GT(d.R_d.col(0).dot(a), 0.0);
  }
}

TEST(DesiredAttitude, GuardsZeroThrustAndThrustAlongTheHeading) {
  const M3 prev = rotationFromRotvec<double>(V3(0.1, -0.2, 0.3));
  const auto z = desiredAttitude<double>(V3::Zero(), 0.0, prev, 1e-3);
  EXPECT_TRUE(z.zero_thrust);
  EXPECT_TRUE(V3(z.R_d.col(2)).isApprox(V3(prev.col(2))));
  EXPECT_TRUE(z.R_d.allFinite());
  const auto s = desiredAttitude<double>(V3(5.0, 0, 0), 0.0, prev, 1e-3);  // b3 = a
  EXPECT_TRUE(s.heading_singular);
  EXPECT_TRUE(s.R_d.allFinite());
  EXPECT_LT((s.R_d.transpose() * s.R_d - M3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(AttitudeError, KinematicsMatchFiniteDifferencesOnRandomSmoothTrajectories) {
  // q̃_v' = ½ Q ω̃ and q̃0' = −½ q̃_vᵀ ω̃ with ω̃ = ω − R̃ᵀ ω_d. The paper's printed R̃ ω_d is
  // checked to be off, so this test can tell the two apart.
  std::mt19937 gen(3u);
  const double h = 1e-5;
  double worst = 0, worst_printed = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const SmoothRotation body = randomRotation(gen), desired = randomRotation(gen);
    for (double t = 0.1; t < 3.0; t += 0.7) {
      const auto qe = [&](double s) { return quatFromRotation<double>(M3(desired.at(s).transpose() * body.at(s))); };
      const V4 q = qe(t);
      if (q(0) < 0.05) continue;  // the sign fix q0 >= 0 is discontinuous at a half turn
      const V4 q_dot_fd = (qe(t + h) - qe(t - h)) / (2 * h);
      const auto a = attitudeError<double>(body.at(t), desired.at(t), body.rate(t), desired.rate(t));
      worst = std::fmax(worst, (a.qv_dot - q_dot_fd.tail<3>()).cwiseAbs().maxCoeff());
      worst = std::fmax(worst, std::fabs(a.q0_dot - q_dot_fd(0)));
      const V3 omega_err_printed = body.rate(t) - a.R_err * desired.rate(t);
      worst_printed = std::fmax(worst_printed, (0.5 * a.Q * omega_err_printed - q_dot_fd.tail<3>()).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_GT(worst_printed, 1e-2);
}

TEST(AttitudeError, DriftTermFMatchesTheSecondDerivativeOfTheErrorQuaternion) {
  // q̃_v'' = f + ½ Q (ω' + I⁻¹ (ω × Iω)) for any trajectory: check f against finite differences.
  std::mt19937 gen(5u);
  M3 I;
  I << 0.19, 0.01, -0.02, 0.01, 0.18, 0.005, -0.02, 0.005, 0.29;
  const M3 I_inv = I.inverse();
  const double h = 1e-4;
  double worst = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const SmoothRotation body = randomRotation(gen), desired = randomRotation(gen);
    for (double t = 0.2; t < 3.0; t += 0.9) {
      const auto qv = [&](double s) {
        return V3(quatFromRotation<double>(M3(desired.at(s).transpose() * body.at(s))).tail<3>());
      };
      if (quatFromRotation<double>(M3(desired.at(t).transpose() * body.at(t)))(0) < 0.1) continue;
      const V3 qv_ddot = (qv(t + h) - 2 * qv(t) + qv(t - h)) / (h * h);
      const V3 w = body.rate(t), wd = desired.rate(t);
      const auto a = attitudeError<double>(body.at(t), desired.at(t), w, wd);
      const V3 f = attitudeDrift<double>(a, w, wd, desired.rateDot(t), I, I_inv);
      const V3 expected = qv_ddot - 0.5 * a.Q * (body.rateDot(t) + I_inv * w.cross(I * w));
      worst = std::fmax(worst, (f - expected).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-4);
}

TEST(Math, RotationVectorOfAQuaternionMatchesAtan2IncludingItsSmallAngleSeries) {
  // rotvecFromQuat's series (|q_v| < 2e-3 q0) against the closed form 2 atan2(|q_v|, q0) q_v/|q_v|,
  // on both sides of the switch and for large angles; and q0 < 0 is never given (q0 >= 0 convention).
  std::mt19937 gen(11u);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 3000; ++i) {
    const V3 axis = randomAxis(gen, N);
    const double angle = std::pow(10.0, -9.0 + 9.5 * std::fabs(std::sin(N(gen))));  // 1e-9 .. ~3 rad
    if (angle >= M_PI) continue;
    const V4 q(std::cos(angle / 2), std::sin(angle / 2) * axis(0), std::sin(angle / 2) * axis(1),
               std::sin(angle / 2) * axis(2));
    const V3 qv = q.tail<3>();
    const V3 closed = (2 * std::atan2(qv.norm(), q(0)) / qv.norm()) * qv;
    EXPECT_LE((rotvecFromQuat(q) - closed).norm(), 1e-15 * closed.norm()) << angle;
    EXPECT_LE((rotvecFromQuat(q) - angle * axis).norm(), 1e-15 * angle + 1e-300) << angle;
  }
  EXPECT_EQ(rotvecFromQuat(V4(1, 0, 0, 0)).norm(), 0.0);
}

TEST(AttitudeError, QuaternionErrorEqualsTheQuaternionOfTheMatrixError) {
  // quatError(quat(R_d), quat(R)) = quat(R_dᵀR) with q̃0 >= 0, for random pairs, near-identical
  // pairs and errors near a half turn (where the sign choice matters).
  std::mt19937 gen(5u);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 3000; ++i) {
    const M3 R_d = rotationFromRotvec<double>(V3(N(gen), N(gen), N(gen)));
    const V3 axis = randomAxis(gen, N);
    const double angle = (i % 3 == 0) ? 1e-6 * std::fabs(N(gen)) : (i % 3 == 1) ? M_PI - 1e-3 * std::fabs(N(gen))
                                                                                 : M_PI * std::fabs(std::sin(N(gen)));
    const M3 R = R_d * rotationFromRotvec<double>(angle * axis);
    V4 q = quatFromRotation(R), q_d = quatFromRotation(R_d);
    if (i % 2) q = -q;  // either sign of the measured quaternion
    const V4 expected = quatFromRotation(M3(R_d.transpose() * R));
    const V4 got = quatError(q_d, q);
    EXPECT_GE(got(0), 0.0);
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-14) << angle;
  }
}

TEST(AttitudeError, IsZeroWhenTheAttitudeAndRateMatch) {
  const M3 R = rotationFromRotvec<double>(V3(0.4, -0.3, 2.0));
  const V3 wd(0.3, -0.1, 0.8);
  const auto a = attitudeError<double>(R, R, wd, wd);
  EXPECT_NEAR(a.q_err(0), 1.0, 1e-15);
  EXPECT_LT(a.q_err.tail<3>().norm(), 1e-15);
  EXPECT_LT(a.omega_err.norm(), 1e-15);
}

}  // namespace
