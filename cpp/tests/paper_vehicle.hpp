// The simulated "paper" vehicle (quadcopter + Ti5 arm + gripper) as the C++ tests, the core
// benchmark and the core fuzzer see it: one place for its nominal numbers.
//
// Source: src/pregme/models/vehicle_paper.toml (sources of each number: src/pregme/models/README.md),
// as the Python plant reports them in `pregme.sim.plant.Plant().vehicle_info` (VehicleInfo): the
// inertia is the one the plant computes from the component build-up, the rotor positions are the
// thrust sites relative to the base's centre of mass. tests/test_paper_vehicle_header.py checks
// every constant here against that VehicleInfo, so the two cannot drift apart.
//
// Frames and units as in pregme/controller.hpp: body FRD, SI units, rotors in PX4 quad-X order
// (1 front-right CCW, 2 rear-left CCW, 3 front-left CW, 4 rear-right CW).
#pragma once

#include "pregme/controller.hpp"

namespace pregme::paper_vehicle {

constexpr double kMass = 7.929;             ///< m_B + m_R: base 5.40 + arm 2.323 + gripper 0.206, kg
constexpr double kGravity = 9.81;           ///< m/s²
constexpr double kInertia[3] = {0.1921919, 0.1894989, 0.3053766};  ///< base, about its CoM, FRD diagonal, kg·m²
/// Rotor thrust points relative to the base's CoM, FRD, m, PX4 order: 0.45 m from the axis
/// (0.90 m wheelbase), 6.93 cm above the CoM.
constexpr double kRotorPos[4][3] = {{0.3182, 0.3182, -0.0692963},
                                    {-0.3182, -0.3182, -0.0692963},
                                    {0.3182, -0.3182, -0.0692963},
                                    {-0.3182, 0.3182, -0.0692963}};
constexpr double kRotorSpin[4] = {1, 1, -1, -1};  ///< +1 CCW seen from above
constexpr double kYawMomentCoeff = 0.025;   ///< drag torque per unit thrust, m
constexpr double kThrustMin = 0.0;          ///< per rotor, N
constexpr double kThrustMax = 41.3;         ///< per rotor, N (thrust-to-weight 2.12)
constexpr double kMotorTimeConstant = 0.05; ///< first-order thrust lag of the plant, s

/// Controller parameters with this vehicle's mass, gravity, inertia and rotors; every gain, the
/// envelopes and `motor_time_constant` (0: no lag compensation) keep ControllerParams' defaults.
template <typename S>
ControllerParams<S> params() {
  ControllerParams<S> p;
  p.mass = S(kMass);
  p.gravity = S(kGravity);
  p.inertia.setZero();
  p.inertia.diagonal() << S(kInertia[0]), S(kInertia[1]), S(kInertia[2]);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 3; ++j) p.rotors.pos_B(i, j) = S(kRotorPos[i][j]);
    p.rotors.spin(i) = S(kRotorSpin[i]);
  }
  p.rotors.yaw_moment_coeff = S(kYawMomentCoeff);
  p.rotors.thrust_min = S(kThrustMin);
  p.rotors.thrust_max = S(kThrustMax);
  return p;
}

/// The base's inertia as a vector of its diagonal, kg·m² (for plants in tests and benchmarks).
template <typename S>
Vec3<S> inertiaDiagonal() {
  return Vec3<S>(S(kInertia[0]), S(kInertia[1]), S(kInertia[2]));
}

}  // namespace pregme::paper_vehicle
