// nanobind glue for the C++ baselines (double precision): the PX4 v1.13 cascade and INDI.
// No logic here: see cpp/include/pregme/px4/ and cpp/include/pregme/indi.hpp.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include <string>

#include <nanobind/stl/string.h>

#include "common.hpp"
#include "pregme/indi.hpp"
#include "pregme/px4/cascade.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {
using namespace pregme::bindings;  // S, V3, V4
namespace px4 = pregme::px4;

nb::dict saturationDict(const px4::MixerSaturation& s) {
  nb::dict d;
  d["roll_pos"] = s.roll_pos; d["roll_neg"] = s.roll_neg;
  d["pitch_pos"] = s.pitch_pos; d["pitch_neg"] = s.pitch_neg;
  d["yaw_pos"] = s.yaw_pos; d["yaw_neg"] = s.yaw_neg;
  d["thrust_pos"] = s.thrust_pos; d["thrust_neg"] = s.thrust_neg;
  d["motor_pos"] = s.motor_pos; d["motor_neg"] = s.motor_neg;
  return d;
}

px4::CascadeInput<S> px4Input(const V3& pos, const V3& vel, const V4& q, const V3& gyro, bool position_new,
                              const V3& pos_sp, const V3& vel_sp, const V3& acc_sp, S yaw_sp, S yawspeed_sp) {
  px4::CascadeInput<S> in;
  in.pos = pos; in.vel = vel; in.q = q; in.gyro = gyro; in.position_new = position_new;
  in.pos_sp = pos_sp; in.vel_sp = vel_sp; in.acc_sp = acc_sp; in.yaw_sp = yaw_sp; in.yawspeed_sp = yawspeed_sp;
  return in;
}

/// CascadeParams / IndiParams as Python sees them: the N-free parameters and the rotor layout
/// (rotor_pos (N, 3) FRD m, rotor_spin (N,)), N = 4, 6 or 8.
template <class Base, template <typename, int> class Typed>
struct WithRotors : Base {
  PosX rotor_pos = quadXPos();
  VX rotor_spin = quadXSpin();
  template <int N>
  Typed<S, N> typed() const {
    Typed<S, N> p;
    static_cast<Base&>(p) = *this;
    p.rotor_pos = rotor_pos;
    p.rotor_spin = rotor_spin;
    return p;
  }
};
using PyCascadeParams = WithRotors<px4::CascadeParamsBase<S>, px4::CascadeParams>;
using PyIndiParams = WithRotors<pregme::IndiParamsBase<S>, pregme::IndiParams>;
using AnyCascade = pregme::AnyRotorCount<px4::Cascade, S>;
using AnyIndi = pregme::AnyRotorCount<pregme::Indi, S>;

pregme::IndiInput<S> indiInput(const V3& pos, const V3& vel, const V4& q, const V3& gyro, const V3& accel,
                               const V3& pos_sp, const V3& vel_sp, const V3& acc_sp, S yaw_sp) {
  pregme::IndiInput<S> in;
  in.pos = pos; in.vel = vel; in.q = q; in.gyro = gyro; in.accel = accel;
  in.pos_sp = pos_sp; in.vel_sp = vel_sp; in.acc_sp = acc_sp; in.yaw_sp = yaw_sp;
  return in;
}
}  // namespace

void bind_baselines(nb::module_& m) {
  using PP = px4::PositionControlParams<S>;
  nb::class_<PP>(m, "Px4PositionParams", "PX4 v1.13 position-control parameters (see px4/position_control.hpp)")
      .def(nb::init<>())
      .def_rw("pos_p", &PP::pos_p).def_rw("vel_p", &PP::vel_p).def_rw("vel_i", &PP::vel_i)
      .def_rw("vel_d", &PP::vel_d).def_rw("vel_max_xy", &PP::vel_max_xy).def_rw("vel_max_up", &PP::vel_max_up)
      .def_rw("vel_max_down", &PP::vel_max_down).def_rw("thr_min", &PP::thr_min).def_rw("thr_max", &PP::thr_max)
      .def_rw("thr_xy_margin", &PP::thr_xy_margin).def_rw("tilt_max", &PP::tilt_max)
      .def_rw("hover_thrust", &PP::hover_thrust);
  using AP = px4::AttitudeControlParams<S>;
  nb::class_<AP>(m, "Px4AttitudeParams", "PX4 v1.13 attitude-control parameters")
      .def(nb::init<>())
      .def_rw("gain", &AP::gain).def_rw("yaw_weight", &AP::yaw_weight).def_rw("rate_max", &AP::rate_max);
  using RP = px4::RateControlParams<S>;
  nb::class_<RP>(m, "Px4RateParams", "PX4 v1.13 rate-control parameters (ideal-form gains K·P, K·I, K·D)")
      .def(nb::init<>())
      .def_rw("p", &RP::p).def_rw("i", &RP::i).def_rw("d", &RP::d).def_rw("ff", &RP::ff)
      .def_rw("int_lim", &RP::int_lim);
  using CP = PyCascadeParams;
  nb::class_<CP>(m, "Px4CascadeParams", "All parameters of the PX4 v1.13 cascade")
      .def(nb::init<>())
      .def_rw("position", &CP::position).def_rw("attitude", &CP::attitude).def_rw("rate", &CP::rate)
      .def_rw("rate_loop_hz", &CP::rate_loop_hz).def_rw("att_rate_hz", &CP::att_rate_hz)
      .def_rw("pos_rate_hz", &CP::pos_rate_hz).def_rw("gyro_cutoff_hz", &CP::gyro_cutoff_hz)
      .def_rw("dgyro_cutoff_hz", &CP::dgyro_cutoff_hz).def_rw("vel_deriv_cutoff_hz", &CP::vel_deriv_cutoff_hz)
      .def_rw("max_position_age", &CP::max_position_age)
      .def_rw("rotor_pos", &CP::rotor_pos, "(N, 3) FRD, m: the mixer's layout (default: quad X, PX4 order)")
      .def_rw("rotor_spin", &CP::rotor_spin, "(N,) +1 CCW seen from above");

  m.def("px4_mixer_scales",
        [](const PosX& pos, const VX& spin) {
          return withRotorCount(rotorCount(pos, spin, "px4_mixer_scales"), [&](auto k) {
            constexpr int N = decltype(k)::value;
            px4::MixerScales<S, N> sc;
            if (!px4::multirotorScales<S, N>(pos, spin, sc))
              throw nb::value_error("the rotor layout cannot produce roll, pitch, yaw and thrust independently");
            Eigen::Matrix<S, 4, Eigen::Dynamic> out(4, N);
            out << sc.roll.transpose(), sc.pitch.transpose(), sc.yaw.transpose(), sc.thrust.transpose();
            return out;
          });
        },
        "rotor_pos"_a, "rotor_spin"_a,
        "PX4's mixer scales (4, N), rows roll, pitch, yaw, thrust, for rotors at rotor_pos (N, 3) FRD m "
        "spinning rotor_spin (N,) (px4/mixer.hpp: PX4's quad_x table for a quad X in PX4 order).");

  using C = AnyCascade;
  nb::class_<C>(m, "Px4Cascade",
                "The PX4 v1.13 multicopter cascade for N = 4, 6 or 8 rotors; update() at the rate-loop rate")
      .def("__init__",
           [](C* c, const CP& p) {
             new (c) C();
             withRotorCount(rotorCount(p.rotor_pos, p.rotor_spin, "Px4CascadeParams"), [&](auto k) {
               constexpr int N = decltype(k)::value;
               c->template emplace<N>(p.template typed<N>());
             });
           },
           "params"_a)
      .def_prop_ro("rotors", &C::rotors)
      .def_prop_ro("layout_ok", [](const C& c) { return c.visit([](const auto& x) { return x.ok(); }); },
                   "False: the rotor layout cannot produce roll, pitch, yaw and thrust independently.")
      .def("reset",
           [](C& c, const V3& pos, const V3& vel, const V4& q, const V3& gyro) {
             c.visit([&](auto& x) { x.reset(px4Input(pos, vel, q, gyro, true, pos, V3::Zero(), V3::Zero(), 0.0, 0.0)); });
           },
           "pos"_a, "vel"_a, "q"_a, "gyro"_a)
      .def("update",
           [](C& c, const V3& pos, const V3& vel, const V4& q, const V3& gyro, bool position_new, const V3& pos_sp,
              const V3& vel_sp, const V3& acc_sp, S yaw_sp, S yawspeed_sp, S dt, bool position_valid, S position_age,
              bool imu_valid) -> VX {
             auto in = px4Input(pos, vel, q, gyro, position_new, pos_sp, vel_sp, acc_sp, yaw_sp, yawspeed_sp);
             in.position_valid = position_valid; in.position_age = position_age; in.imu_valid = imu_valid;
             return c.visit([&](auto& x) { return VX(x.update(in, dt).motors); });
           },
           "pos"_a, "vel"_a, "q"_a, "gyro"_a, "position_new"_a, "pos_sp"_a, "vel_sp"_a, "acc_sp"_a, "yaw_sp"_a,
           "yawspeed_sp"_a, "dt"_a, "position_valid"_a = true, "position_age"_a = 0.0, "imu_valid"_a = true,
           "One rate-loop tick; returns the motor values o_i in [0, 1] (PX4 order)")
      .def("status",
           [](const C& c) {
             return c.visit([](const auto& x) {
             const auto& s = x.status();
             nb::dict d;
             d["motors"] = VX(s.motors); d["torque_sp"] = s.torque_sp; d["thrust_sp"] = s.thrust_sp;
             d["thr_sp_W"] = s.thr_sp_W; d["q_sp"] = s.q_sp; d["rate_sp"] = s.rate_sp;
             d["gyro_filtered"] = s.gyro_filtered; d["ang_accel"] = s.ang_accel; d["vel_int"] = s.vel_int;
             d["rate_int"] = s.rate_int; d["saturation"] = saturationDict(s.saturation);
             d["position_ran"] = s.position_ran; d["attitude_ran"] = s.attitude_ran;
             d["position_invalid"] = s.position_invalid;
             d["position_stale"] = s.position_stale; d["imu_invalid"] = s.imu_invalid;
             d["position_stale_count"] = s.position_stale_count; d["imu_invalid_count"] = s.imu_invalid_count;
             return d;
             });
           })
      // What the adapter reads every tick, without building status()'s dict and arrays.
      .def("status_flags",
           [](const C& c) {
             return c.visit([](const auto& x) {
               const auto& s = x.status();
               const auto& m = s.saturation;
               const bool rate_saturated =
                   m.roll_pos || m.roll_neg || m.pitch_pos || m.pitch_neg || m.yaw_pos || m.yaw_neg;
               return nb::make_tuple(s.position_invalid, rate_saturated, s.position_stale, s.imu_invalid);
             });
           },
           "(position_invalid, rate_saturated, position_stale, imu_invalid) of the last update.");

  // The cascade's pieces alone, for replaying a flight log's loops open-loop (pregme replay).
  using RC = px4::RateControl<S>;
  nb::class_<RC>(m, "Px4RateControl", "PX4 v1.13 body-rate PID alone (see px4/rate_control.hpp)")
      .def(nb::init<const RP&>(), "params"_a)
      .def("reset", &RC::reset)
      .def("set_saturation",
           [](RC& c, const Eigen::Matrix<bool, 3, 1>& pos, const Eigen::Matrix<bool, 3, 1>& neg) {
             c.setSaturation(pos, neg);
           },
           "positive"_a, "negative"_a, "Per axis: the previous allocation could not add / remove torque.")
      .def("update",
           [](RC& c, const V3& rate, const V3& rate_sp, const V3& ang_accel, S dt, bool landed) -> V3 {
             return c.update(rate, rate_sp, ang_accel, dt, landed);
           },
           "rate"_a, "rate_sp"_a, "ang_accel"_a, "dt"_a, "landed"_a = false,
           "Normalised torque; the integrator runs only when not landed.")
      .def_prop_ro("integral", [](const RC& c) -> V3 { return c.integral(); });
  using AC = px4::AttitudeControl<S>;
  nb::class_<AC>(m, "Px4AttitudeControl", "PX4 v1.13 attitude P law alone (see px4/attitude_control.hpp)")
      .def(nb::init<const AP&>(), "params"_a)
      .def("update", [](const AC& c, const V4& q, const V4& q_sp, S yawspeed_ff) -> V3 { return c.update(q, q_sp, yawspeed_ff); },
           "q"_a, "q_sp"_a, "yawspeed_ff"_a, "Body-rate setpoint [rad/s]; yawspeed_ff about world z (NaN: none).");
  using LP = px4::LowPass2p<S, 3>;
  nb::class_<LP>(m, "Px4LowPass2p", "2nd-order Butterworth low-pass on 3-vectors (see px4/filters.hpp)")
      .def(nb::init<>())
      .def("design", &LP::design, "fs"_a, "fc"_a)
      .def("reset", [](LP& f, const V3& x0) { f.reset(x0); }, "x0"_a)
      .def("apply", [](LP& f, const V3& x) -> V3 { return f.apply(x); }, "x"_a);

  using IP = PyIndiParams;
  nb::class_<IP>(m, "IndiParams", "INDI parameters (see indi.hpp)")
      .def(nb::init<>())
      .def_rw("mass", &IP::mass).def_rw("inertia", &IP::inertia).def_rw("rotor_pos", &IP::rotor_pos)
      .def_rw("rotor_spin", &IP::rotor_spin).def_rw("yaw_moment_coeff", &IP::yaw_moment_coeff)
      .def_rw("thrust_min", &IP::thrust_min).def_rw("thrust_max", &IP::thrust_max)
      .def_rw("motor_time_constant", &IP::motor_time_constant).def_rw("gravity", &IP::gravity)
      .def_rw("filter_cutoff_hz", &IP::filter_cutoff_hz).def_rw("k_att", &IP::k_att).def_rw("k_rate", &IP::k_rate)
      .def_rw("k_pos", &IP::k_pos).def_rw("k_vel", &IP::k_vel).def_rw("rate_max", &IP::rate_max)
      .def_rw("vel_max_xy", &IP::vel_max_xy).def_rw("vel_max_z", &IP::vel_max_z)
      .def_rw("acc_incr_max_xy", &IP::acc_incr_max_xy).def_rw("acc_incr_max_z", &IP::acc_incr_max_z)
      .def_rw("tilt_max", &IP::tilt_max).def_rw("max_position_age", &IP::max_position_age);
  using I = AnyIndi;
  nb::class_<I>(m, "Indi", "INDI attitude + position controller for N = 4, 6 or 8 rotors; update() at the controller rate")
      .def("__init__",
           [](I* c, const IP& p) {
             new (c) I();
             withRotorCount(rotorCount(p.rotor_pos, p.rotor_spin, "IndiParams"), [&](auto k) {
               constexpr int N = decltype(k)::value;
               c->template emplace<N>(p.template typed<N>());
             });
           },
           "params"_a)
      .def_prop_ro("rotors", &I::rotors)
      .def_prop_ro("effectiveness_ok", [](const I& c) { return c.visit([](const auto& x) { return x.effectivenessOk(); }); },
                   "False: the rotor layout cannot produce roll, pitch, yaw and thrust independently.")
      .def("reset",
           [](I& c, const V3& pos, const V3& vel, const V4& q, const V3& gyro, const V3& accel, const VX& thrust0) {
             c.visit([&](auto& x) {
               constexpr int N = std::decay_t<decltype(x)>::kRotors;
               if (thrust0.size() != N)
                 throw nb::value_error(("rotor_thrust0: " + std::to_string(thrust0.size()) + " values for " +
                                        std::to_string(N) + " rotors").c_str());
               x.reset(indiInput(pos, vel, q, gyro, accel, pos, V3::Zero(), V3::Zero(), 0.0), pregme::VecN<S, N>(thrust0));
             });
           },
           "pos"_a, "vel"_a, "q"_a, "gyro"_a, "accel"_a, "rotor_thrust0"_a)
      .def("update",
           [](I& c, const V3& pos, const V3& vel, const V4& q, const V3& gyro, const V3& accel, const V3& pos_sp,
              const V3& vel_sp, const V3& acc_sp, S yaw_sp, S dt, bool position_valid, S position_age,
              bool imu_valid) -> VX {
             auto in = indiInput(pos, vel, q, gyro, accel, pos_sp, vel_sp, acc_sp, yaw_sp);
             in.position_valid = position_valid; in.position_age = position_age; in.imu_valid = imu_valid;
             return c.visit([&](auto& x) { return VX(x.update(in, dt).rotor_thrust); });
           },
           "pos"_a, "vel"_a, "q"_a, "gyro"_a, "accel"_a, "pos_sp"_a, "vel_sp"_a, "acc_sp"_a, "yaw_sp"_a, "dt"_a,
           "position_valid"_a = true, "position_age"_a = 0.0, "imu_valid"_a = true,
           "One tick; returns the rotor thrust commands in N (PX4 order)")
      .def("effectiveness", [](const I& c) {
        return c.visit([](const auto& x) { return Eigen::Matrix<S, 4, Eigen::Dynamic>(x.effectiveness()); });
      }, "B (4, N): rows τx, τy, τz, T")
      .def("status", [](const I& c) {
        return c.visit([](const auto& x) {
        const auto& s = x.status();
        nb::dict d;
        d["rotor_thrust"] = VX(s.rotor_thrust); d["u_filtered"] = VX(s.u_filtered); d["u_actuator"] = VX(s.u_actuator);
        d["torque"] = s.torque; d["thrust"] = s.thrust; d["omega_dot_f"] = s.omega_dot_f;
        d["accel_f"] = s.accel_f; d["nu"] = s.nu; d["q_sp"] = s.q_sp; d["thrust_sp"] = s.thrust_sp;
        d["yaw_scale"] = s.yaw_scale; d["saturated"] = s.saturated; d["input_invalid"] = s.input_invalid;
        d["position_stale"] = s.position_stale; d["imu_invalid"] = s.imu_invalid;
        return d;
        });
      })
      // What the adapter reads every tick, without building status()'s dict and arrays.
      .def("status_flags",
           [](const I& c) {
             return c.visit([](const auto& x) {
               const auto& s = x.status();
               return nb::make_tuple(s.input_invalid, s.saturated, s.position_stale, s.imu_invalid);
             });
           },
           "(input_invalid, saturated, position_stale, imu_invalid) of the last update.");
}
