// The registered C++ controllers as the compiled trial loop calls them: the same core objects the
// Python adapters hold (pregme/controllers/*.py), called directly, with each adapter's few lines of
// glue (validity flags, ESC curve, held command, log values) written out here once more. Every
// line below has its Python twin in that adapter; keep them in step.
//
// N rotors (4, 6 or 8) and k arm joints (0..kMaxArmJoints): each wrapper is a template on N over
// the core object of that N; make*Trial() picks the one the Python adapter's object holds
// (pregme/rotor_count.hpp). Construction checks sizes (std::invalid_argument); update() never
// allocates.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "pregme/controller.hpp"
#include "pregme/flight/controller.hpp"
#include "pregme/indi.hpp"
#include "pregme/px4/cascade.hpp"
#include "pregme/rotor_count.hpp"
#include "references.hpp"

namespace pregme::sim {

/// What the controller sees at one tick (controllers.base.SensorData).
struct Sensors {
  double t = 0.0;
  Vec3d p_W{}, v_W{};
  std::array<double, 4> q_WB{1.0, 0.0, 0.0, 0.0};
  Vec3d omega_B{}, accel_B{};
  std::array<double, kMaxArmJoints> joint_pos{}, joint_vel{};  // the first n_joints entries are read
  int n_joints = kArmJoints;
  double mocap_stamp = 0.0;
  bool mocap_new = true, mocap_valid = true, imu_valid = true;
  double mocapAge() const { return t - mocap_stamp; }
  /// The arm's n joint angles (rad) and rates (rad/s), 0 <= n <= kMaxArmJoints; the rest stay 0.
  void setJoints(const double* q, const double* qd, int n) {
    n_joints = n;
    for (int j = 0; j < kMaxArmJoints; ++j) {
      joint_pos[j] = j < n ? q[j] : 0.0;
      joint_vel[j] = j < n ? qd[j] : 0.0;
    }
  }
};

/// The setpoint at one tick (controllers.base.Reference).
struct Ref {
  Vec3d p_W{}, v_W{}, a_W{};
  double yaw = 0.0;
  bool new_manoeuvre = false;
};

/// Log keys the runner records from Command.log (runner._LOG_KEYS, in that order).
enum LogKey { kRhoP, kBetaP, kRhoQ, kBetaQ, kQErrV, kDeltaHatV, kDeltaHatW, kNumLogKeys };

/// A controller's output at one tick (controllers.base.Command), with the logged internals.
struct Command {
  std::array<double, kMaxRotors> rotor_thrust{};  // N, rotor order; the first n_rotors entries are set
  int n_rotors = kNumRotors;
  double thrust = 0.0;
  Vec3d torque{};
  Vec3d log[kNumLogKeys]{};
  unsigned log_mask = 0;  // bit k: log[k] present
  double status = 0.0;
};

inline Eigen::Vector3d v3(const Vec3d& a) { return Eigen::Vector3d(a[0], a[1], a[2]); }
inline Eigen::Vector4d v4(const std::array<double, 4>& a) { return Eigen::Vector4d(a[0], a[1], a[2], a[3]); }
inline void put(Vec3d& out, const Eigen::Vector3d& v) { out = {v[0], v[1], v[2]}; }

/// The Python adapters' core objects, one type per controller whatever N (rotor_count.hpp).
using AnyPreGME = AnyRotorCount<PreGMEController, double>;
using AnyCascade = AnyRotorCount<px4::Cascade, double>;
using AnyIndi = AnyRotorCount<Indi, double>;
using AnyFlight = AnyRotorCount<flight::FlightController, double>;

/// Rotor thrusts to (torque FRD, collective) with the adapter's 4×N matrix W (rows τx, τy, τz, T,
/// row-major), each row summed left to right (numpy's W @ f for N = 4).
template <int N>
void wrench(const double* W, const std::array<double, kMaxRotors>& f, double& thrust, Vec3d& torque) {
  double w[4];
  for (int i = 0; i < 4; ++i) {
    double acc = W[N * i] * f[0];
    for (int j = 1; j < N; ++j) acc += W[N * i + j] * f[j];
    w[i] = acc;
  }
  torque = {w[0], w[1], w[2]};
  thrust = w[3];
}

/// Exactly n numbers for `what` (a constructor's check, not the step's).
inline void expectSize(const std::vector<double>& v, std::size_t n, const char* what) {
  if (v.size() != n)
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(v.size()) + " numbers, expected " +
                                std::to_string(n));
}

/// controllers.base.motor_thrust_N, then clipped to the rotor limits (px4 and pregme-flight adapters).
struct EscCurve {
  double thrust_min = 0.0, thrust_max = 0.0, omega_min_ratio = 0.0;
  bool has_ratio = false;
  double thrust(double o) const {
    o = std::min(std::max(o, 0.0), 1.0);
    const double r = omega_min_ratio;
    const double f = has_ratio ? thrust_max * std::pow(r + (1.0 - r) * o, 2.0) : thrust_max * o;
    return std::min(std::max(f, thrust_min), thrust_max);
  }
};

class TrialController {
 public:
  virtual ~TrialController() = default;
  virtual void update(const Sensors& s, const Ref& r, double dt, Command& out) = 0;
};

/// pregme, pregme-checked, baseline-2, baseline-3, gme-linear (controllers/pregme.py PreGMEAdapter).
template <int N>
class PreGMETrial final : public TrialController {
 public:
  explicit PreGMETrial(PreGMEController<double, N>& c) : c_(c) {}

  void update(const Sensors& s, const Ref& r, double dt, Command& out) override {
    VehicleState<double> x;
    x.p_W = v3(s.p_W);
    x.v_W = v3(s.v_W);
    x.q_WB = v4(s.q_WB);
    x.omega_B = v3(s.omega_B);
    Setpoint<double> sp;
    sp.p_W = v3(r.p_W);
    sp.v_W = v3(r.v_W);
    sp.a_W = v3(r.a_W);
    sp.yaw = r.yaw;
    // restart_manoeuvre(strict=False) validates first and skips non-finite input (ValueError: pass)
    if (r.new_manoeuvre && x.p_W.allFinite() && x.v_W.allFinite() && x.q_WB.allFinite() &&
        x.omega_B.allFinite() && sp.p_W.allFinite() && sp.v_W.allFinite() && sp.a_W.allFinite() &&
        std::isfinite(sp.yaw) && x.q_WB.norm() > 1e-6) {
      c_.restartManoeuvre(x, sp);
    }
    MeasurementHealth<double> h;
    h.position_valid = s.mocap_valid;
    h.position_age = s.mocapAge();
    h.attitude_valid = s.imu_valid;
    const auto& a = c_.update(x, sp, dt, s.mocap_new && s.mocap_valid, h);
    for (int i = 0; i < N; ++i) out.rotor_thrust[i] = a.rotor_thrust[i];
    out.n_rotors = N;
    out.thrust = a.thrust;
    put(out.torque, a.torque);
    const auto& d = c_.diagnostics();
    put(out.log[kRhoP], d.rho_p);
    put(out.log[kBetaP], d.beta_p);
    put(out.log[kDeltaHatV], d.delta_hat_v);
    put(out.log[kDeltaHatW], d.delta_hat_w);
    put(out.log[kRhoQ], d.rho_q);
    put(out.log[kBetaQ], d.beta_q);
    put(out.log[kQErrV], Eigen::Vector3d(d.q_err.template tail<3>()));
    out.log_mask = (1u << kNumLogKeys) - 1u;
    out.status = static_cast<double>(c_.status().flags);
  }

 private:
  PreGMEController<double, N>& c_;
};

inline std::unique_ptr<TrialController> makePreGMETrial(AnyPreGME& c) {
  return c.visit([](auto& x) -> std::unique_ptr<TrialController> {
    return std::make_unique<PreGMETrial<std::decay_t<decltype(x)>::kRotors>>(x);
  });
}

// Status bits of the px4, indi and pregme-flight adapters (their modules' STATUS_*).
inline constexpr std::uint32_t kPositionStaleBit = 1u << 10, kImuInvalidBit = 1u << 11;

/// px4 (controllers/px4.py Px4Controller). W: the adapter's _wrench (4×N, row-major); last: its
/// _last (N).
template <int N>
class Px4Trial final : public TrialController {
 public:
  Px4Trial(px4::Cascade<double, N>& c, const EscCurve& esc, const double* W, const double* last) : c_(c), esc_(esc) {
    for (int i = 0; i < 4 * N; ++i) W_[i] = W[i];
    for (int i = 0; i < N; ++i) last_[i] = last[i];
  }

  void update(const Sensors& s, const Ref& r, double dt, Command& out) override {
    px4::CascadeInput<double> in;
    in.pos = v3(s.p_W);
    in.vel = v3(s.v_W);
    in.q = v4(s.q_WB);
    in.gyro = v3(s.omega_B);
    in.position_new = s.mocap_new && s.mocap_valid;
    in.pos_sp = v3(r.p_W);
    in.vel_sp = v3(r.v_W);
    in.acc_sp = v3(r.a_W);
    in.yaw_sp = r.yaw;
    in.yawspeed_sp = 0.0;
    in.position_valid = s.mocap_valid;
    in.position_age = s.mocapAge();
    in.imu_valid = s.imu_valid;
    const VecN<double, N> motors = c_.update(in, dt).motors;
    std::array<double, kMaxRotors> f{};
    double sum = 0.0;  // the adapter's math.isfinite(sum(f)): left to right
    for (int i = 0; i < N; ++i) {
      f[i] = esc_.thrust(motors[i]);
      sum += f[i];
    }
    if (!std::isfinite(sum)) f = last_;  // cannot happen; never pass a NaN on
    last_ = f;
    out.rotor_thrust = f;
    out.n_rotors = N;
    wrench<N>(W_, f, out.thrust, out.torque);
    const auto& st = c_.status();
    const auto& m = st.saturation;
    const bool rate_saturated = m.roll_pos || m.roll_neg || m.pitch_pos || m.pitch_neg || m.yaw_pos || m.yaw_neg;
    out.status = static_cast<double>((st.position_invalid ? 1u : 0u) | (rate_saturated ? 2u : 0u) |
                                     (st.position_stale ? kPositionStaleBit : 0u) |
                                     (st.imu_invalid ? kImuInvalidBit : 0u));
    out.log_mask = 0;
  }

 private:
  px4::Cascade<double, N>& c_;
  EscCurve esc_;
  double W_[4 * N];
  std::array<double, kMaxRotors> last_{};
};

inline std::unique_ptr<TrialController> makePx4Trial(AnyCascade& c, const EscCurve& esc, const std::vector<double>& W,
                                                     const std::vector<double>& last) {
  return c.visit([&](auto& x) -> std::unique_ptr<TrialController> {
    constexpr int N = std::decay_t<decltype(x)>::kRotors;
    expectSize(W, 4 * N, "wrench");
    expectSize(last, N, "last_thrust");
    return std::make_unique<Px4Trial<N>>(x, esc, W.data(), last.data());
  });
}

/// indi (controllers/indi.py IndiController).
template <int N>
class IndiTrial final : public TrialController {
 public:
  explicit IndiTrial(Indi<double, N>& c) : c_(c) {
    const auto E = c_.effectiveness();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < N; ++j) W_[N * i + j] = E(i, j);
  }

  void update(const Sensors& s, const Ref& r, double dt, Command& out) override {
    IndiInput<double> in;
    in.pos = v3(s.p_W);
    in.vel = v3(s.v_W);
    in.q = v4(s.q_WB);
    in.gyro = v3(s.omega_B);
    in.accel = v3(s.accel_B);
    in.pos_sp = v3(r.p_W);
    in.vel_sp = v3(r.v_W);
    in.acc_sp = v3(r.a_W);
    in.yaw_sp = r.yaw;
    in.position_valid = s.mocap_valid;
    in.position_age = s.mocapAge();
    in.imu_valid = s.imu_valid;
    const VecN<double, N> f = c_.update(in, dt).rotor_thrust;
    for (int i = 0; i < N; ++i) out.rotor_thrust[i] = f[i];
    out.n_rotors = N;
    wrench<N>(W_, out.rotor_thrust, out.thrust, out.torque);
    const auto& st = c_.status();
    out.status = static_cast<double>((st.input_invalid ? 1u : 0u) | (st.saturated ? 2u : 0u) |
                                     (st.position_stale ? kPositionStaleBit : 0u) |
                                     (st.imu_invalid ? kImuInvalidBit : 0u));
    out.log_mask = 0;
  }

 private:
  Indi<double, N>& c_;
  double W_[4 * N];
};

inline std::unique_ptr<TrialController> makeIndiTrial(AnyIndi& c) {
  return c.visit([](auto& x) -> std::unique_ptr<TrialController> {
    return std::make_unique<IndiTrial<std::decay_t<decltype(x)>::kRotors>>(x);
  });
}

/// The pregme-flight adapter's own state (controllers/flight.py FlightAdapter: _yaw_prev,
/// _yaw_rate, _t_pos, _joints_last (k), _last (N)).
struct FlightAdapterState {
  double yaw_prev = 0.0, yaw_rate = 0.0, t_pos = 0.0;
  std::array<double, kMaxArmJoints> joints_last{};
  int n_joints = kArmJoints;
  std::array<double, kMaxRotors> last{};
};

/// pregme-flight, pregme-flight-latest (controllers/flight.py FlightAdapter). W: the adapter's
/// _wrench (4×N, row-major).
template <int N>
class FlightTrial final : public TrialController {
 public:
  using AdapterState = FlightAdapterState;

  FlightTrial(flight::FlightController<double, N>& c, const EscCurve& esc, const double* W, const AdapterState& st)
      : c_(c), esc_(esc), st_(st) {
    for (int i = 0; i < 4 * N; ++i) W_[i] = W[i];
  }

  void update(const Sensors& s, const Ref& r, double dt, Command& out) override {
    const bool tick = s.mocap_new && s.mocap_valid;
    if (std::isfinite(dt) && dt > 0.0) st_.t_pos += dt;
    if (tick) {
      const double yaw = r.yaw;
      const double step = yaw - st_.yaw_prev;
      if (std::isfinite(step) && st_.t_pos > 0.0) {
        const double rate = std::remainder(step, 2.0 * M_PI) / st_.t_pos;
        st_.yaw_rate = std::isfinite(rate) ? rate : 0.0;
        st_.yaw_prev = yaw;
      } else {
        st_.yaw_rate = 0.0;
        if (std::isfinite(yaw)) st_.yaw_prev = yaw;
      }
      st_.t_pos = 0.0;
    }
    // The adapter keeps a sample of its own joint count k whose angles are all finite.
    const int k = st_.n_joints;
    bool joints_ok = s.n_joints == k;
    for (int j = 0; j < k && joints_ok; ++j) joints_ok = std::isfinite(s.joint_pos[j]);
    if (joints_ok)
      for (int j = 0; j < k; ++j) st_.joints_last[j] = s.joint_pos[j];
    flight::FlightState<double> x;
    x.p_W = v3(s.p_W);
    x.v_W = v3(s.v_W);
    x.q_WB = v4(s.q_WB);
    x.omega_B = v3(s.omega_B);
    for (int j = 0; j < k; ++j) x.joint_pos[j] = st_.joints_last[j];
    flight::FlightSetpoint<double> sp;
    sp.p_W = v3(r.p_W);
    sp.v_W = v3(r.v_W);
    sp.a_W = v3(r.a_W);
    sp.yaw = r.yaw;
    sp.yaw_rate = st_.yaw_rate;
    const flight::FlightHealth<double> health{s.mocap_valid, s.mocapAge(), s.imu_valid};
    const auto& o = c_.update(x, sp, dt, tick, health);
    std::array<double, kMaxRotors> f{};
    bool finite = true;
    for (int i = 0; i < N; ++i) {
      f[i] = esc_.thrust(o.motor[i]);
      finite = finite && std::isfinite(f[i]);
    }
    if (!finite) f = st_.last;
    st_.last = f;
    out.rotor_thrust = f;
    out.n_rotors = N;
    wrench<N>(W_, f, out.thrust, out.torque);
    const auto& d = c_.diagnostics();
    put(out.log[kDeltaHatV], d.delta_hat_v);
    put(out.log[kDeltaHatW], d.delta_hat_w);
    put(out.log[kBetaP], d.k_beta_p);
    put(out.log[kBetaQ], d.k_beta_q);
    put(out.log[kQErrV], Eigen::Vector3d(d.q_err.template tail<3>()));
    out.log_mask = (1u << kDeltaHatV) | (1u << kDeltaHatW) | (1u << kBetaP) | (1u << kBetaQ) | (1u << kQErrV);
    out.status = static_cast<double>(c_.flags());
  }

 private:
  flight::FlightController<double, N>& c_;
  EscCurve esc_;
  double W_[4 * N];
  AdapterState st_;
};

/// joints_last: the adapter's _joints_last (k <= kMaxArmJoints); last: its _last (N).
inline std::unique_ptr<TrialController> makeFlightTrial(AnyFlight& c, const EscCurve& esc, const std::vector<double>& W,
                                                        FlightAdapterState st, const std::vector<double>& joints_last,
                                                        const std::vector<double>& last) {
  if (joints_last.size() > static_cast<std::size_t>(kMaxArmJoints))
    throw std::invalid_argument("flight_joints_last: more than kMaxArmJoints joints");
  st.n_joints = static_cast<int>(joints_last.size());
  for (std::size_t j = 0; j < joints_last.size(); ++j) st.joints_last[j] = joints_last[j];
  return c.visit([&](auto& x) -> std::unique_ptr<TrialController> {
    constexpr int N = std::decay_t<decltype(x)>::kRotors;
    expectSize(W, 4 * N, "wrench");
    expectSize(last, N, "last_thrust");
    for (int i = 0; i < N; ++i) st.last[i] = last[i];
    return std::make_unique<FlightTrial<N>>(x, esc, W.data(), st);
  });
}

}  // namespace pregme::sim
