// nanobind glue for pregme-flight (double precision). No logic here: see cpp/include/pregme/flight/.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include <string>

#include "common.hpp"
#include "pregme/flight/controller.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {
using namespace pregme::bindings;  // S, V3, V4, M3 and the state/setpoint builders
namespace fl = pregme::flight;

/// FlightParams as Python sees it: the N-free parameters and the mixer's rotor layout.
struct PyFlightParams : fl::FlightParamsBase<S> {
  PosX rotor_pos = quadXPos();
  VX rotor_spin = quadXSpin();
  template <int N>
  fl::FlightParams<S, N> typed() const {
    fl::FlightParams<S, N> p;
    static_cast<fl::FlightParamsBase<S>&>(p) = *this;
    p.rotor_pos = rotor_pos;
    p.rotor_spin = rotor_spin;
    return p;
  }
};
using AnyFlight = pregme::AnyRotorCount<fl::FlightController, S>;

/// The arm's k joint angles (k <= kMaxArmJoints), the rest 0.
fl::JointVector<S> jointVector(const VX& joints) {
  if (joints.size() > pregme::kMaxArmJoints)
    throw nb::value_error(("joint_pos: " + std::to_string(joints.size()) + " joints; at most " +
                           std::to_string(pregme::kMaxArmJoints)).c_str());
  fl::JointVector<S> q = fl::JointVector<S>::Zero();
  q.head(joints.size()) = joints;
  return q;
}

fl::FlightState<S> makeState(const V3& p, const V3& v, const V4& q, const V3& w, const VX& joints) {
  auto x = rigidBodyState<fl::FlightState<S>>(p, v, q, w);
  x.joint_pos = jointVector(joints);
  return x;
}

fl::FlightSetpoint<S> makeSetpoint(const V3& p, const V3& v, const V3& a, S yaw, S yaw_rate) {
  auto sp = positionSetpoint<fl::FlightSetpoint<S>>(p, v, a, yaw);
  sp.yaw_rate = yaw_rate;
  return sp;
}

template <int N>
nb::dict diagnosticsDict(const fl::FlightController<S, N>& c) {
  const auto& d = c.diagnostics();
  nb::dict o;
  o["e_p"] = d.e_p; o["k_beta_p"] = d.k_beta_p; o["s_p"] = d.s_p; o["a_cmd"] = d.a_cmd;
  o["thr"] = d.thr; o["delta_hat_v"] = d.delta_hat_v; o["delta_inj"] = d.delta_inj;
  o["v_hat"] = d.v_hat; o["k_beta_q"] = d.k_beta_q; o["s_q"] = d.s_q; o["q_err"] = d.q_err;
  o["delta_hat_w"] = d.delta_hat_w; o["tau"] = d.tau; o["p_C"] = d.p_C; o["dv_c"] = d.dv_c;
  o["dw_c"] = d.dw_c; o["R_d"] = d.R_d;
  return o;
}
}  // namespace

void bind_flight(nb::module_& m) {
  m.def("flight_clamped_gain", &fl::clampedGain<S>, "e"_a, "L"_a, "c1"_a, "c2"_a, "e_max"_a = 20.0,
        "The flight code's gain function G(e; L) with its error clamp.");
  m.def("flight_hover_thrust_mapping", &fl::hoverThrustMapping<S>, "a_cmd"_a, "params"_a,
        "Normalised thrust vector (NED) of a commanded acceleration (PX4's hover-thrust mapping).");
  m.def("flight_com_rate_feedforward", &fl::comRateFeedforward<S>, "p_C"_a, "m_tot"_a, "R"_a, "I_inv"_a);
  m.def("flight_com_velocity_feedforward", &fl::comVelocityFeedforward<S>, "p_C"_a, "m_tot"_a,
        "omega"_a, "R"_a);

  nb::class_<fl::FlightEsoShape<S>>(m, "FlightEsoShape")
      .def(nb::init<>())
      .def_rw("c1", &fl::FlightEsoShape<S>::c1)
      .def_rw("c2", &fl::FlightEsoShape<S>::c2)
      .def_rw("eps", &fl::FlightEsoShape<S>::eps)
      .def_rw("e_max", &fl::FlightEsoShape<S>::e_max);

  nb::class_<fl::WeightedPresetParams<S>>(m, "WeightedPresetParams")
      .def(nb::init<>())
      .def_rw("l", &fl::WeightedPresetParams<S>::l)
      .def_rw("w", &fl::WeightedPresetParams<S>::w)
      .def_rw("eps", &fl::WeightedPresetParams<S>::eps)
      .def_rw("k", &fl::WeightedPresetParams<S>::k)
      .def_rw("c_div", &fl::WeightedPresetParams<S>::c_div)
      .def_rw("restart_all_axes", &fl::WeightedPresetParams<S>::restart_all_axes);

  nb::class_<fl::InjectionParams<S>>(m, "InjectionParams")
      .def(nb::init<>())
      .def_rw("limit", &fl::InjectionParams<S>::limit)
      .def_rw("cutoff_hz", &fl::InjectionParams<S>::cutoff_hz)
      .def_rw("dead_zone", &fl::InjectionParams<S>::dead_zone);

  nb::class_<fl::ThrustParams<S>>(m, "ThrustParams")
      .def(nb::init<>())
      .def_rw("hover", &fl::ThrustParams<S>::hover)
      .def_rw("thr_min", &fl::ThrustParams<S>::thr_min)
      .def_rw("thr_max", &fl::ThrustParams<S>::thr_max)
      .def_rw("tilt_max", &fl::ThrustParams<S>::tilt_max);

  nb::class_<fl::ArmModel<S>>(m, "ArmModel")
      .def(nb::init<>())
      .def_rw("mount_pos_B", &fl::ArmModel<S>::mount_pos_B)
      .def_rw("mount_R_B", &fl::ArmModel<S>::mount_R_B)
      .def_rw("base_mass", &fl::ArmModel<S>::base_mass)
      .def_rw("base_com", &fl::ArmModel<S>::base_com)
      .def_rw("tool_mass", &fl::ArmModel<S>::tool_mass)
      .def_rw("tool_com", &fl::ArmModel<S>::tool_com)
      .def_rw("total_mass", &fl::ArmModel<S>::total_mass)
      .def_rw("n_joints", &fl::ArmModel<S>::n_joints, "links in the chain, 0..8 (set_link raises it)")
      .def("set_link",
           [](fl::ArmModel<S>& a, int j, const V3& origin_pos, const M3& origin_R, const V3& axis,
              S mass, const V3& com) {
             if (j < 0 || j >= pregme::kMaxArmJoints) throw nb::index_error("link index must be in 0..7");
             if (j >= a.n_joints) a.n_joints = j + 1;
             a.origin_pos[j] = origin_pos;
             a.origin_R[j] = origin_R;
             a.axis[j] = axis.normalized();
             a.mass[j] = mass;
             a.com[j] = com;
           },
           "j"_a, "origin_pos"_a, "origin_R"_a, "axis"_a, "mass"_a, "com"_a)
      .def("first_moment", [](const fl::ArmModel<S>& a, const VX& q) { return V3(a.firstMoment(jointVector(q))); },
           "q"_a, "Σ m r about the base CoM, FRD, kg·m (q: the k joint angles, rad).")
      .def("com_offset", [](const fl::ArmModel<S>& a, const VX& q) { return V3(a.comOffset(jointVector(q))); },
           "q"_a, "p_C, FRD, m.");

  using P = PyFlightParams;
  nb::class_<P>(m, "FlightParams")
      .def(nb::init<>())
      .def_rw("Lambda_p", &P::Lambda_p).def_rw("K_p", &P::K_p).def_rw("L1", &P::L1).def_rw("L2", &P::L2)
      .def_rw("eso_p", &P::eso_p).def_rw("preset_p", &P::preset_p)
      .def_rw("injection_protection", &P::injection_protection).def_rw("injection", &P::injection)
      .def_rw("thrust", &P::thrust).def_rw("inertia", &P::inertia).def_rw("Lambda_q", &P::Lambda_q)
      .def_rw("K_q", &P::K_q).def_rw("L_w", &P::L_w).def_rw("eso_w", &P::eso_w)
      .def_rw("delta_w_max", &P::delta_w_max).def_rw("preset_q", &P::preset_q)
      .def_rw("tau_coe", &P::tau_coe).def_rw("rate_max", &P::rate_max)
      .def_rw("flip_quaternion", &P::flip_quaternion).def_rw("com_feedforward", &P::com_feedforward)
      .def_rw("arm", &P::arm).def_rw("eso_height_gate", &P::eso_height_gate)
      .def_rw("eso_gate_z", &P::eso_gate_z).def_rw("eso_compensation", &P::eso_compensation)
      .def_rw("accel_feedforward", &P::accel_feedforward)
      .def_rw("thrust_max_N", &P::thrust_max_N).def_rw("max_position_age", &P::max_position_age)
      .def_rw("thrust_z_slew", &P::thrust_z_slew)
      .def_rw("rotor_pos", &P::rotor_pos, "(N, 3) FRD, m: the mixer's layout (default: quad X, PX4 order)")
      .def_rw("rotor_spin", &P::rotor_spin, "(N,) +1 CCW seen from above")
      .def("valid", [](const P& p) { return p.valid(); });

  using C = AnyFlight;
  nb::class_<C>(m, "FlightController", "pregme-flight for N = 4, 6 or 8 rotors (N from params.rotor_pos)")
      .def(nb::init<>())
      .def("configure",
           [](C& c, const P& p) {
             return withRotorCount(rotorCount(p.rotor_pos, p.rotor_spin, "FlightParams"), [&](auto k) {
               constexpr int N = decltype(k)::value;
               return c.template emplace<N>().configure(p.template typed<N>());
             });
           },
           "params"_a)
      .def_prop_ro("rotors", &C::rotors)
      .def("params_ok", [](const C& c) { return c.visit([](const auto& x) { return x.paramsOk(); }); })
      .def("layout_ok", [](const C& c) { return c.visit([](const auto& x) { return x.layoutOk(); }); },
           "False: the rotor layout cannot produce roll, pitch, yaw and thrust independently.")
      .def("reset",
           [](C& c, const V3& p, const V3& v, const V4& q, const V3& w, const VX& j, const V3& pd,
              const V3& vd, const V3& ad, S yaw, S yaw_rate) {
             const auto x0 = makeState(p, v, q, w, j);
             return c.visit([&](auto& x) { return x.reset(x0, makeSetpoint(pd, vd, ad, yaw, yaw_rate)); });
           },
           "p_W"_a, "v_W"_a, "q_WB"_a, "omega_B"_a, "joint_pos"_a, "p_d"_a, "v_d"_a, "a_d"_a, "yaw"_a,
           "yaw_rate"_a)
      .def("update",
           [](C& c, const V3& p, const V3& v, const V4& q, const V3& w, const VX& j, const V3& pd,
              const V3& vd, const V3& ad, S yaw, S yaw_rate, S dt, bool position_tick, bool position_valid,
              S position_age, bool imu_valid) {
             const fl::FlightHealth<S> health{position_valid, position_age, imu_valid};
             const auto x0 = makeState(p, v, q, w, j);
             return c.visit([&](auto& x) {
               const auto& o = x.update(x0, makeSetpoint(pd, vd, ad, yaw, yaw_rate), dt, position_tick, health);
               return nb::make_tuple(VX(o.rotor_thrust), VX(o.motor), V3(o.torque_norm), o.thrust_norm,
                                     x.flags());
             });
           },
           "p_W"_a, "v_W"_a, "q_WB"_a, "omega_B"_a, "joint_pos"_a, "p_d"_a, "v_d"_a, "a_d"_a, "yaw"_a,
           "yaw_rate"_a, "dt"_a, "position_tick"_a, "position_valid"_a = true, "position_age"_a = 0.0,
           "imu_valid"_a = true,
           "One attitude tick: returns (rotor_thrust_N, motor, torque_norm, thrust_norm, flags).")
      .def("log_values",
           [](const C& c) {
             return c.visit([](const auto& x) {
               const auto& d = x.diagnostics();
               Eigen::Matrix<S, 21, 1> v;
               v << d.delta_hat_v, d.delta_hat_w, d.delta_inj, d.k_beta_p, d.k_beta_q,
                   d.q_err.template tail<3>(), d.p_C;
               return v;
             });
           },
           "delta_hat_v, delta_hat_w, delta_inj, k_beta_p, k_beta_q, q_err_v, p_C (3 each) in one array.")
      .def("flags", [](const C& c) { return c.visit([](const auto& x) { return x.flags(); }); })
      .def("diagnostics", [](const C& c) { return c.visit([](const auto& x) { return diagnosticsDict(x); }); })
      .def("position_eso_state",
           [](const C& c) {
             return c.visit([](const auto& x) {
               const auto& e = x.positionEso();
               return nb::make_tuple(V3(e.stage1State()), V3(e.stage2State()), V3(e.velocityEstimate()),
                                     V3(e.estimate()));
             });
           })
      .def("preset_position",
           [](const C& c) {
             return c.visit([](const auto& x) {
               const auto& p = x.positionPreset();
               return nb::make_tuple(V3(p.time()), V3(p.c()), V3(p.b()), V3(p.beta0()));
             });
           });

  m.attr("FLIGHT_OK") = static_cast<int>(fl::kFlightOk);
  m.attr("FLIGHT_INVALID_INPUT") = static_cast<int>(fl::kFlightInvalidInput);
  m.attr("FLIGHT_NOT_RESET") = static_cast<int>(fl::kFlightNotReset);
  m.attr("FLIGHT_SMALL_Q0") = static_cast<int>(fl::kFlightSmallQ0);
  m.attr("FLIGHT_ESO_GATED") = static_cast<int>(fl::kFlightEsoGated);
  m.attr("FLIGHT_TORQUE_CLIPPED") = static_cast<int>(fl::kFlightTorqueClipped);
  m.attr("FLIGHT_MIXER_SATURATED") = static_cast<int>(fl::kFlightMixerSaturated);
  m.attr("FLIGHT_POSITION_STALE") = static_cast<int>(fl::kFlightPositionStale);
  m.attr("FLIGHT_IMU_INVALID") = static_cast<int>(fl::kFlightImuInvalid);
}
