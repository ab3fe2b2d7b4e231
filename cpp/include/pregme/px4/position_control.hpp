// pregme/px4/position_control.hpp — PX4 v1.13 multicopter position control, re-implemented from
// the specification in reference/px4-v1.13-cascade.md §1 (PositionControl.cpp, ControlMath.cpp).
//
// Position P -> velocity PID (D on the filtered measured velocity derivative) -> acceleration
// -> normalised thrust vector with hover thrust and tilt limit -> vertical-first saturation with
// the horizontal margin -> both anti-windup schemes -> integrator (z clamped to g).
//
// Conventions: world NED, thrust normalised to [0, 1], a thrust vector T in NED with T_z < 0
// lifting; |T| is the normalised collective. Setpoint components may be NaN (PX4's meaning:
// "not controlled"); states must be finite. Templated on the scalar, no heap, no exceptions.
#pragma once

#include <algorithm>
#include <cmath>

#include "pregme/math.hpp"
#include "pregme/types.hpp"

namespace pregme::px4 {

template <typename S> using Vec2 = Eigen::Matrix<S, 2, 1>;

/// PX4's g (CONSTANTS_ONE_G), m/s².
template <typename S> inline constexpr S kOneG = S(9.80665);

/// sp + x per element, where a NaN sp is replaced by x and a NaN x leaves sp unchanged.
template <typename S>
Vec3<S> addIfNotNan(const Vec3<S>& sp, const Vec3<S>& x) {
  Vec3<S> out = sp;
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(sp(i)) && std::isfinite(x(i))) out(i) = sp(i) + x(i);
    else if (!std::isfinite(sp(i))) out(i) = x(i);
  }
  return out;
}

/// NaN (or inf) entries set to zero.
template <typename S>
Vec3<S> zeroIfNan(Vec3<S> v) {
  for (int i = 0; i < 3; ++i) if (!std::isfinite(v(i))) v(i) = S(0);
  return v;
}

/// ControlMath::constrainXY: limit ‖v0 + v1‖ to vmax, giving v0 (the P part) priority over v1
/// (the feed-forward). Branch order as in PX4 (see the reference, §1a).
template <typename S>
Vec2<S> constrainXY(const Vec2<S>& v0, const Vec2<S>& v1, S vmax) {
  const Vec2<S> sum = v0 + v1;
  if (sum.norm() <= vmax) return sum;                        // 1: fits
  if (v0.norm() >= vmax) return v0.normalized() * vmax;      // 2: P alone saturates
  if ((v1 - v0).norm() < S(0.001)) return v0.normalized() * vmax;  // 3: v1 ≈ v0
  if (v0.norm() < S(0.001)) return v1.normalized() * vmax;   // 4: no P part
  // 5: v0 + s·u with s >= 0 on the circle of radius vmax, u = v1/‖v1‖.
  const Vec2<S> u = v1.normalized();
  const S m = u.dot(v0);
  const S c = v0.squaredNorm() - vmax * vmax;  // < 0 here, so the root is real
  const S s = -m + std::sqrt(m * m - c);
  return v0 + s * u;
}

/// ControlMath::limitTilt: rotate the unit vector body_unit towards world_unit so that the
/// angle between them is at most max_angle [rad]. If they are parallel the tilt direction is x.
template <typename S>
void limitTilt(Vec3<S>& body_unit, const Vec3<S>& world_unit, S max_angle) {
  const S dot = std::clamp(body_unit.dot(world_unit), S(-1), S(1));
  const S angle = std::min(std::acos(dot), max_angle);
  Vec3<S> rejection = body_unit - dot * world_unit;
  if (rejection.squaredNorm() < S(1.1920929e-07)) rejection(0) = S(1);  // FLT_EPSILON as PX4
  body_unit = std::cos(angle) * world_unit + std::sin(angle) * rejection.normalized();
}

/// ControlMath::bodyzToAttitude: rotation matrix R_WB whose third column is body_z (normalised;
/// (0,0,1) if ~0) and whose heading is yaw_sp [rad]. Handles the inverted and the horizontal cases.
template <typename S>
Mat3<S> bodyzToAttitude(Vec3<S> body_z, S yaw_sp) {
  if (body_z.squaredNorm() < S(1.1920929e-07)) body_z = Vec3<S>(S(0), S(0), S(1));
  body_z.normalize();
  const Vec3<S> y_c(-std::sin(yaw_sp), std::cos(yaw_sp), S(0));
  Vec3<S> body_x = y_c.cross(body_z);
  if (body_z(2) < S(0)) body_x = -body_x;  // keep the nose forward when inverted
  if (std::abs(body_z(2)) < S(1e-6)) body_x = Vec3<S>(S(0), S(0), S(1));  // thrust horizontal
  body_x.normalize();
  const Vec3<S> body_y = body_z.cross(body_x);
  Mat3<S> r;
  r.col(0) = body_x;
  r.col(1) = body_y;
  r.col(2) = body_z;
  return r;
}

/// Parameters (v1.13 defaults). Units in brackets; ranges are checked by the Python layer.
template <typename S>
struct PositionControlParams {
  Vec3<S> pos_p{S(0.95), S(0.95), S(1.0)};       ///< MPC_XY_P, MPC_Z_P [1/s]
  Vec3<S> vel_p{S(1.8), S(1.8), S(4.0)};         ///< MPC_*_VEL_P_ACC [m/s² per m/s]
  Vec3<S> vel_i{S(0.4), S(0.4), S(2.0)};         ///< MPC_*_VEL_I_ACC [m/s² per m]
  Vec3<S> vel_d{S(0.2), S(0.2), S(0.0)};         ///< MPC_*_VEL_D_ACC [m/s² per m/s²]
  S vel_max_xy{S(12)};                           ///< MPC_XY_VEL_MAX [m/s]
  S vel_max_up{S(3)};                            ///< MPC_Z_VEL_MAX_UP [m/s]
  S vel_max_down{S(1)};                          ///< MPC_Z_VEL_MAX_DN [m/s]
  S thr_min{S(0.12)};                            ///< MPC_THR_MIN [-]
  S thr_max{S(1.0)};                             ///< MPC_THR_MAX [-]
  S thr_xy_margin{S(0.3)};                       ///< MPC_THR_XY_MARG [-]
  S tilt_max{S(45.0 * M_PI / 180.0)};            ///< MPC_TILTMAX_AIR [rad]
  S hover_thrust{S(0.5)};                        ///< MPC_THR_HOVER, clamped to [0.1, 0.9] [-]
};

/// What one update produced, for logging and tests.
template <typename S>
struct PositionControlStatus {
  bool valid{false};     ///< inputs were valid and the outputs were updated
  Vec3<S> vel_sp{Vec3<S>::Zero()};
  Vec3<S> acc_sp{Vec3<S>::Zero()};
  Vec3<S> thr_sp{Vec3<S>::Zero()};  ///< normalised thrust vector, NED
  Vec3<S> vel_int{Vec3<S>::Zero()};
  Vec3<S> vel_err_integrated{Vec3<S>::Zero()};  ///< e_v after both anti-windup schemes
};

/// PositionControl: one call of update() per estimator sample (~100 Hz).
template <typename S>
class PositionControl {
 public:
  explicit PositionControl(const PositionControlParams<S>& p = {}) { setParams(p); }

  void setParams(const PositionControlParams<S>& p) {
    p_ = p;
    p_.hover_thrust = std::clamp(p.hover_thrust, S(0.1), S(0.9));
  }
  const PositionControlParams<S>& params() const { return p_; }

  /// Clear the velocity integrator.
  void reset() { vel_int_.setZero(); status_ = {}; }

  /// One step. pos/vel: estimate (NED, m, m/s); vel_dot: filtered velocity derivative (m/s²);
  /// pos_sp/vel_sp/acc_sp: setpoints (NaN = not controlled); dt [s] > 0.
  /// Returns false (outputs unchanged) if the state or the setpoint is invalid.
  bool update(const Vec3<S>& pos, const Vec3<S>& vel, const Vec3<S>& vel_dot,
              const Vec3<S>& pos_sp, const Vec3<S>& vel_ff, const Vec3<S>& acc_ff, S dt) {
    status_.valid = inputValid(pos, vel, vel_dot, pos_sp, vel_ff, acc_ff) && dt > S(0);
    if (!status_.valid) return false;
    const S g = kOneG<S>;

    // 1a: position P with constrainXY priority, vertical limits.
    const Vec3<S> vel_sp_pos = p_.pos_p.cwiseProduct(pos_sp - pos);
    Vec3<S> vel_sp = addIfNotNan(vel_ff, vel_sp_pos);
    const Vec3<S> vel_sp_p = zeroIfNan(vel_sp_pos);
    const Vec2<S> xy = constrainXY<S>(vel_sp_p.template head<2>(),
                                      (vel_sp - vel_sp_p).template head<2>(), p_.vel_max_xy);
    vel_sp(0) = xy(0);
    vel_sp(1) = xy(1);
    vel_sp(2) = std::clamp(vel_sp(2), -p_.vel_max_up, p_.vel_max_down);

    // 1b: velocity PID, D on the measured derivative.
    Vec3<S> vel_err = vel_sp - vel;
    const Vec3<S> acc_pid = p_.vel_p.cwiseProduct(vel_err) + vel_int_ - p_.vel_d.cwiseProduct(vel_dot);
    const Vec3<S> acc_sp = addIfNotNan(acc_ff, acc_pid);

    // 1c: acceleration -> thrust vector.
    Vec3<S> thr_sp = accelerationToThrust(acc_sp);

    // 1d.1: vertical anti-windup on the unsaturated thrust.
    if ((thr_sp(2) >= -p_.thr_min && vel_err(2) >= S(0)) ||
        (thr_sp(2) <= -p_.thr_max && vel_err(2) <= S(0))) {
      vel_err(2) = S(0);
    }
    // 1d.2: vertical priority, keeping a horizontal margin.
    thr_sp = saturateVerticalFirst(thr_sp);
    // 1d.3: horizontal tracking anti-windup.
    const Vec2<S> acc_prod = thr_sp.template head<2>() * (g / p_.hover_thrust);
    const Vec2<S> acc_sp_xy = acc_sp.template head<2>();
    const Vec2<S> acc_lim = acc_sp_xy.squaredNorm() > acc_prod.squaredNorm() ? acc_prod : acc_sp_xy;
    const S arw_gain = S(2) / p_.vel_p(0);
    vel_err.template head<2>() -= arw_gain * (acc_sp_xy - acc_lim);
    // 1d.4: integrate; z clamped to g.
    vel_err = zeroIfNan(vel_err);
    vel_int_ += p_.vel_i.cwiseProduct(vel_err) * dt;
    vel_int_(2) = std::copysign(std::min(std::abs(vel_int_(2)), g), vel_int_(2));

    status_.vel_sp = vel_sp;
    status_.acc_sp = acc_sp;
    status_.thr_sp = thr_sp;
    status_.vel_int = vel_int_;
    status_.vel_err_integrated = vel_err;
    return true;
  }

  /// 1c: body z from the horizontal acceleration (gravity always assumed), tilt-limited, and the
  /// collective from the vertical acceleration through the hover thrust; at least thr_min.
  Vec3<S> accelerationToThrust(const Vec3<S>& acc_sp) const {
    const S g = kOneG<S>;
    Vec3<S> body_z = Vec3<S>(-acc_sp(0), -acc_sp(1), g).normalized();
    limitTilt<S>(body_z, Vec3<S>(S(0), S(0), S(1)), p_.tilt_max);
    S collective = acc_sp(2) * (p_.hover_thrust / g) - p_.hover_thrust;
    collective /= body_z(2);  // = body_z·e_z > 0 after the tilt limit (tilt_max < 90°)
    collective = std::min(collective, -p_.thr_min);
    return body_z * collective;
  }

  /// 1d.2: T_z limited so that min(‖T_xy‖, margin) stays available horizontally, then T_xy
  /// scaled into what is left of thr_max.
  Vec3<S> saturateVerticalFirst(Vec3<S> thr_sp) const {
    const S thr_max_sq = p_.thr_max * p_.thr_max;
    const S xy_norm = thr_sp.template head<2>().norm();
    const S allocated_xy = std::min(xy_norm, p_.thr_xy_margin);
    const S z_max_sq = thr_max_sq - allocated_xy * allocated_xy;
    thr_sp(2) = std::max(thr_sp(2), -std::sqrt(std::max(z_max_sq, S(0))));
    const S xy_max_sq = thr_max_sq - thr_sp(2) * thr_sp(2);
    const S xy_max = xy_max_sq > S(0) ? std::sqrt(xy_max_sq) : S(0);
    if (xy_norm > xy_max) thr_sp.template head<2>() *= xy_max / xy_norm;
    return thr_sp;
  }

  const PositionControlStatus<S>& status() const { return status_; }
  const Vec3<S>& velocityIntegral() const { return vel_int_; }
  void setVelocityIntegral(const Vec3<S>& i) { vel_int_ = i; }

 private:
  static bool inputValid(const Vec3<S>& pos, const Vec3<S>& vel, const Vec3<S>& vel_dot,
                         const Vec3<S>& pos_sp, const Vec3<S>& vel_ff, const Vec3<S>& acc_ff) {
    for (int i = 0; i < 3; ++i) {
      const bool has_sp = std::isfinite(pos_sp(i)) || std::isfinite(vel_ff(i)) || std::isfinite(acc_ff(i));
      if (!has_sp) return false;
      if (std::isfinite(pos_sp(i)) && !std::isfinite(pos(i))) return false;
      // PX4 checks the velocity state only for a velocity setpoint; a position setpoint feeds
      // the velocity loop too, so it needs it as well (else a NaN state gives a NaN thrust).
      const bool vel_controlled = std::isfinite(pos_sp(i)) || std::isfinite(vel_ff(i));
      if (vel_controlled && !(std::isfinite(vel(i)) && std::isfinite(vel_dot(i)))) return false;
    }
    // x and y both controlled or both free, per kind of setpoint.
    if (std::isfinite(pos_sp(0)) != std::isfinite(pos_sp(1))) return false;
    if (std::isfinite(vel_ff(0)) != std::isfinite(vel_ff(1))) return false;
    if (std::isfinite(acc_ff(0)) != std::isfinite(acc_ff(1))) return false;
    return true;
  }

  PositionControlParams<S> p_;
  Vec3<S> vel_int_{Vec3<S>::Zero()};
  PositionControlStatus<S> status_;
};

}  // namespace pregme::px4
