// pregme/types.hpp — scalar-generic Eigen types and the conventions shared by the whole core.
//
// Conventions (stated once here; every other header follows them):
//  * Frames: world NED (suffix _W), body FRD (suffix _B); n = e3 = [0, 0, 1] points down.
//  * Rotations: R_WB maps body vectors to world vectors, v_W = R_WB v_B.
//  * Quaternions: Hamilton product, scalar-first (w, x, y, z), stored as Vec4<S>
//    (not Eigen::Quaternion, whose storage order is x, y, z, w). q_WB maps body to world.
//  * SI units everywhere (m, s, kg, N, N·m, rad).
//  * Everything is templated on the scalar S (float for embedded, double for simulation),
//    uses fixed-size Eigen types only (no heap), and reports problems through status flags,
//    never exceptions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross()
#include <Eigen/LU>        // inverse(), determinant() of fixed-size matrices

namespace pregme {

template <typename S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S> using Vec4 = Eigen::Matrix<S, 4, 1>;
template <typename S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S> using Mat4 = Eigen::Matrix<S, 4, 4>;
template <typename S> using Mat34 = Eigen::Matrix<S, 3, 4>;
template <typename S> using Mat43 = Eigen::Matrix<S, 4, 3>;

/// Number of rotors of the quad-X vehicle (the default rotor count N of every rotor-templated type).
inline constexpr int kNumRotors = 4;

/// Rotor counts the bindings, the compiled loop and the vehicle files accept (each controller is
/// instantiated for these N); the compiled loop's fixed arrays hold at most kMaxRotors rotors.
inline constexpr int kMaxRotors = 8;

/// Arm joints the compiled loop and the controllers' arm models hold at most (0: no arm).
inline constexpr int kMaxArmJoints = 8;

template <typename S, int N> using VecN = Eigen::Matrix<S, N, 1>;

}  // namespace pregme
