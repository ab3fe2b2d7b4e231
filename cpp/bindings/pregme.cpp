// nanobind glue for the PreGME core (double precision). No logic here: see cpp/include/pregme/.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/tuple.h>

#include <nanobind/stl/string.h>

#include "common.hpp"
#include "pregme/allocation.hpp"
#include "pregme/attitude.hpp"
#include "pregme/controller.hpp"
#include "pregme/envelope.hpp"
#include "pregme/eso.hpp"
#include "pregme/limits.hpp"
#include "pregme/math.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {
using namespace pregme::bindings;  // S, V3, V4, M3 and the state/setpoint builders

pregme::VehicleState<S> makeState(const V3& p, const V3& v, const V4& q, const V3& w) {
  return rigidBodyState<pregme::VehicleState<S>>(p, v, q, w);
}

pregme::Setpoint<S> makeSetpoint(const V3& p, const V3& v, const V3& a, S yaw) {
  return positionSetpoint<pregme::Setpoint<S>>(p, v, a, yaw);
}

/// RotorGeometry as Python sees it: N rows, N = 4, 6 or 8 chosen by the arrays given.
struct PyRotorGeometry {
  PosX pos_B = PosX::Zero(4, 3);
  VX spin = quadXSpin();
  S yaw_moment_coeff = S(0.016), thrust_min = S(0), thrust_max = S(20);

  int rotors() const { return rotorCount(pos_B, spin, "RotorGeometry"); }
  template <int N>
  pregme::RotorGeometry<S, N> typed() const {
    pregme::RotorGeometry<S, N> g;
    g.pos_B = pos_B;
    g.spin = spin;
    g.yaw_moment_coeff = yaw_moment_coeff;
    g.thrust_min = thrust_min;
    g.thrust_max = thrust_max;
    return g;
  }
};

/// ControllerParams as Python sees it: the N-free parameters and a PyRotorGeometry.
struct PyControllerParams : pregme::ControllerParamsBase<S> {
  PyRotorGeometry rotors{};
  template <int N>
  pregme::ControllerParams<S, N> typed() const {
    pregme::ControllerParams<S, N> p;
    static_cast<pregme::ControllerParamsBase<S>&>(p) = *this;
    p.rotors = rotors.template typed<N>();
    return p;
  }
};

using AnyAllocator = pregme::AnyRotorCount<pregme::Allocator, S>;
using AnyPreGME = pregme::AnyRotorCount<pregme::PreGMEController, S>;

/// Why an allocator refused its geometry, in words (empty: it did not).
template <class A>
const char* allocationProblem(const A& a) {
  using St = typename A::Status;
  switch (a.status()) {
    case St::kOk: return "";
    case St::kNotConfigured: return "not configured";
    case St::kNonFinite: return "a rotor position, spin or limit is not finite";
    case St::kBadLimits: return "the rotor thrust limits need 0 <= thrust_min < thrust_max";
    case St::kRankDeficient:
      return "the rotor layout cannot produce roll, pitch, yaw and thrust independently (rank B < 4)";
  }
  return "unknown";
}

/// Configure c (re-built for the parameters' N if that differs); false: invalid parameters.
bool configurePreGME(AnyPreGME& c, const PyControllerParams& p) {
  const int n = p.rotors.rotors();
  return withRotorCount(n, [&](auto k) {
    constexpr int N = decltype(k)::value;
    if (c.rotors() != N) c.template emplace<N>();
    return c.visit([&](auto& ctrl) {
      if constexpr (std::decay_t<decltype(ctrl)>::kRotors == N) return ctrl.configure(p.template typed<N>());
      else return false;  // not reached: emplaced above
    });
  });
}

template <int N>
nb::dict diagnosticsDict(const pregme::PreGMEController<S, N>& c) {
  const auto& d = c.diagnostics();
  nb::dict out;
  out["t_manoeuvre_p"] = d.t_manoeuvre_p;
  out["t_manoeuvre_q"] = d.t_manoeuvre_q;
  out["rho_p"] = d.rho_p;
  out["beta_p"] = d.beta_p;
  out["z_p"] = d.z_p;
  out["s_p"] = d.s_p;
  out["rho_q"] = d.rho_q;
  out["beta_q"] = d.beta_q;
  out["z_q"] = d.z_q;
  out["s_q"] = d.s_q;
  out["delta_hat_v"] = d.delta_hat_v;
  out["delta_hat_w"] = d.delta_hat_w;
  out["T_vec"] = d.T_vec;
  out["T_vec_demand"] = d.T_vec_demand;
  out["c_p"] = d.c_p;
  out["peak_accel_p"] = d.peak_accel_p;
  out["R_d"] = d.R_d;
  out["q_err"] = d.q_err;
  out["omega_d"] = d.omega_d;
  out["omega_d_dot"] = d.omega_d_dot;
  out["thrust_cmd"] = d.thrust_cmd;
  out["torque_cmd"] = d.torque_cmd;
  return out;
}
}  // namespace

void bind_pregme(nb::module_& m) {
  nb::enum_<pregme::ObserverGain>(m, "ObserverGain", "Observer gain function g(e).")
      .value("VARIABLE", pregme::ObserverGain::kVariable, "g(e) = e / (w + (d/2) sech e)")
      .value("LINEAR", pregme::ObserverGain::kLinear, "g(e) = e / w");

  m.def("gain_function", &pregme::gainFunction<S>, "e"_a, "w"_a, "d"_a,
        "gain"_a = pregme::ObserverGain::kVariable, "The ESO gain function g(e), overflow-free.");
  m.def("gain_function_slope", &pregme::gainFunctionSlope<S>, "e"_a, "w"_a, "d"_a,
        "gain"_a = pregme::ObserverGain::kVariable, "dg/de, analytic.");

  nb::class_<pregme::EsoParams<S>>(m, "EsoParams")
      .def(nb::init<>())
      .def_rw("alpha", &pregme::EsoParams<S>::alpha)
      .def_rw("eps", &pregme::EsoParams<S>::eps)
      .def_rw("w", &pregme::EsoParams<S>::w)
      .def_rw("d", &pregme::EsoParams<S>::d)
      .def_rw("gain", &pregme::EsoParams<S>::gain)
      .def("valid", &pregme::EsoParams<S>::valid);

  nb::class_<pregme::VariableGainEso<S>>(m, "VariableGainEso")
      .def(nb::init<const pregme::EsoParams<S>&>(), "params"_a)
      .def("reset", &pregme::VariableGainEso<S>::reset, "x"_a)
      .def("update", &pregme::VariableGainEso<S>::update, "x"_a, "u"_a, "dt"_a)
      .def_prop_ro("estimate", &pregme::VariableGainEso<S>::estimate)
      .def_prop_ro("aux_state", &pregme::VariableGainEso<S>::auxState)
      .def_prop_ro("error", &pregme::VariableGainEso<S>::error)
      .def("small_error_bandwidth", &pregme::VariableGainEso<S>::smallErrorBandwidth);

  nb::class_<pregme::EnvelopeParams<S>>(m, "EnvelopeParams")
      .def(nb::init<>())
      .def_rw("rho0", &pregme::EnvelopeParams<S>::rho0)
      .def_rw("rho_inf", &pregme::EnvelopeParams<S>::rho_inf)
      .def_rw("l", &pregme::EnvelopeParams<S>::l)
      .def_rw("c", &pregme::EnvelopeParams<S>::c)
      .def("valid", &pregme::EnvelopeParams<S>::valid);

  nb::class_<pregme::PerformanceEnvelope<S>>(m, "PerformanceEnvelope")
      .def(nb::init<const pregme::EnvelopeParams<S>&>(), "params"_a)
      .def("rho", &pregme::PerformanceEnvelope<S>::rho, "t"_a);

  nb::class_<pregme::PresetTrajectory<S>>(m, "PresetTrajectory")
      .def(nb::init<const pregme::EnvelopeParams<S>&>(), "params"_a)
      .def("restart", [](pregme::PresetTrajectory<S>& p, const V3& xi0, const V3& xi0_dot) {
        p.restart(xi0, xi0_dot);
      }, "xi0"_a, "xi0_dot"_a)
      .def_prop_ro("b", &pregme::PresetTrajectory<S>::b)
      .def_prop_ro("c", &pregme::PresetTrajectory<S>::c)
      .def("restart_with_rate", [](pregme::PresetTrajectory<S>& p, const V3& xi0, const V3& xi0_dot,
                                   const V3& c) { p.restart(xi0, xi0_dot, c); },
           "xi0"_a, "xi0_dot"_a, "c"_a, "Restart with the rate c (3,) chosen for this manoeuvre.")
      .def("sample", [](const pregme::PresetTrajectory<S>& p, S t) {
        const auto s = p.sample(t);
        return nb::make_tuple(s.beta, s.beta_dot, s.beta_ddot);
      }, "t"_a, "(beta, beta_dot, beta_ddot) at t seconds since restart.");

  nb::class_<PyRotorGeometry>(m, "RotorGeometry",
                              "Rotor layout and limits; N = 4, 6 or 8 rows (allocation.hpp)")
      .def(nb::init<>())
      .def_rw("pos_B", &PyRotorGeometry::pos_B, "(N, 3) FRD, m, from the centre of mass")
      .def_rw("spin", &PyRotorGeometry::spin, "(N,) +1 CCW seen from above, -1 CW")
      .def_rw("yaw_moment_coeff", &PyRotorGeometry::yaw_moment_coeff)
      .def_rw("thrust_min", &PyRotorGeometry::thrust_min)
      .def_rw("thrust_max", &PyRotorGeometry::thrust_max);

  nb::class_<AnyAllocator>(m, "Allocator")
      .def(nb::init<>())
      .def("configure", [](AnyAllocator& a, const PyRotorGeometry& g) {
        return withRotorCount(g.rotors(), [&](auto k) {
          constexpr int N = decltype(k)::value;
          return a.template emplace<N>().configure(g.template typed<N>());
        });
      }, "geometry"_a)
      .def_prop_ro("effectiveness", [](const AnyAllocator& a) {
        return a.visit([](const auto& x) { return Eigen::Matrix<S, 4, Eigen::Dynamic>(x.effectiveness()); });
      }, "B (4, N): rows T, τx, τy, τz")
      .def_prop_ro("problem", [](const AnyAllocator& a) {
        return std::string(a.visit([](const auto& x) { return allocationProblem(x); }));
      }, "Why configure() refused the geometry, in words ('' if it did not).")
      .def("allocate", [](const AnyAllocator& a, S T, const V3& tau) {
        return a.visit([&](const auto& x) {
          const auto r = x.allocate(T, tau);
          return nb::make_tuple(VX(r.rotor_thrust), r.thrust, V3(r.torque), r.thrust_saturated,
                                r.torque_saturated);
        });
      }, "thrust"_a, "torque"_a,
      "(rotor_thrust (N,), thrust, torque (3,), thrust_saturated, torque_saturated).");

  nb::class_<pregme::LoopParams<S>>(m, "LoopParams")
      .def(nb::init<>())
      .def_rw("envelope", &pregme::LoopParams<S>::envelope)
      .def_rw("alpha", &pregme::LoopParams<S>::alpha)
      .def_rw("eps", &pregme::LoopParams<S>::eps)
      .def_rw("K", &pregme::LoopParams<S>::K)
      .def_rw("Lambda", &pregme::LoopParams<S>::Lambda);

  using CP = PyControllerParams;
  nb::class_<CP>(m, "ControllerParams")
      .def(nb::init<>())
      .def_rw("mass", &CP::mass)
      .def_rw("inertia", &CP::inertia)
      .def_rw("gravity", &CP::gravity)
      .def_rw("rotors", &CP::rotors)
      .def_rw("position", &CP::position)
      .def_rw("attitude", &CP::attitude)
      .def_rw("w", &CP::w)
      .def_rw("d", &CP::d)
      .def_rw("gain", &CP::gain)
      .def_rw("eso_compensation", &CP::eso_compensation)
      .def_rw("preset_trajectory", &CP::preset_trajectory)
      .def_rw("envelope_shaping", &CP::envelope_shaping)
      .def_rw("restart_attitude_on_manoeuvre", &CP::restart_attitude_on_manoeuvre)
      .def_rw("q0_min", &CP::q0_min)
      .def_rw("min_thrust", &CP::min_thrust)
      .def_rw("omega_d_filter_s", &CP::omega_d_filter_s)
      .def_rw("omega_d_max", &CP::omega_d_max)
      .def_rw("omega_d_dot_max", &CP::omega_d_dot_max)
      .def_rw("omega_d_feedforward", &CP::omega_d_feedforward)
      .def_rw("motor_time_constant", &CP::motor_time_constant)
      .def_rw("max_position_age", &CP::max_position_age)
      .def_rw("eso_motor_model", &CP::eso_motor_model)
      .def_rw("saturation_limits", &CP::saturation_limits)
      .def_rw("tilt_max", &CP::tilt_max)
      .def_rw("thrust_max_share", &CP::thrust_max_share)
      .def_rw("thrust_min_share", &CP::thrust_min_share)
      .def_rw("feasible_preset", &CP::feasible_preset)
      .def_rw("preset_accel_share", &CP::preset_accel_share)
      .def_rw("preset_attitude_share", &CP::preset_attitude_share)
      .def_rw("preset_lag_rate", &CP::preset_lag_rate)
      .def_rw("preset_envelope_margin", &CP::preset_envelope_margin)
      .def_rw("restart_attitude_envelope", &CP::restart_attitude_envelope)
      .def("valid", &CP::valid);

  m.attr("STATUS_INVALID_INPUT") = static_cast<unsigned>(pregme::kInvalidInput);
  m.attr("STATUS_INVALID_PARAMS") = static_cast<unsigned>(pregme::kInvalidParams);
  m.attr("STATUS_NOT_RESET") = static_cast<unsigned>(pregme::kNotReset);
  m.attr("STATUS_THRUST_SATURATED") = static_cast<unsigned>(pregme::kThrustSaturated);
  m.attr("STATUS_TORQUE_SATURATED") = static_cast<unsigned>(pregme::kTorqueSaturated);
  m.attr("STATUS_Q0_GUARD") = static_cast<unsigned>(pregme::kQ0Guard);
  m.attr("STATUS_ZERO_THRUST_VECTOR") = static_cast<unsigned>(pregme::kZeroThrustVector);
  m.attr("STATUS_HEADING_SINGULAR") = static_cast<unsigned>(pregme::kHeadingSingular);
  m.attr("STATUS_ENVELOPE_TOO_SMALL") = static_cast<unsigned>(pregme::kEnvelopeTooSmall);
  m.attr("STATUS_OMEGA_D_CLAMPED") = static_cast<unsigned>(pregme::kOmegaDClamped);
  m.attr("STATUS_POSITION_STALE") = static_cast<unsigned>(pregme::kPositionStale);
  m.attr("STATUS_ATTITUDE_STALE") = static_cast<unsigned>(pregme::kAttitudeStale);
  m.attr("STATUS_TILT_LIMITED") = static_cast<unsigned>(pregme::kTiltLimited);
  m.attr("STATUS_THRUST_LIMITED") = static_cast<unsigned>(pregme::kThrustLimited);
  m.attr("STATUS_PRESET_INFEASIBLE") = static_cast<unsigned>(pregme::kPresetInfeasible);

  using C = AnyPreGME;
  nb::class_<C>(m, "PreGMEController",
                "The PreGME controller for the rotor count of params.rotors (N = 4, 6 or 8)")
      .def("__init__", [](C* c, const CP& p) { new (c) C(); configurePreGME(*c, p); }, "params"_a)
      .def("configure", &configurePreGME, "params"_a)
      .def_prop_ro("rotors", &C::rotors, "N, the rotor count it was built for")
      .def_prop_ro("params_ok", [](const C& c) { return c.visit([](const auto& x) { return x.paramsOk(); }); })
      .def_prop_ro("allocation_problem", [](const C& c) {
        return std::string(c.visit([](const auto& x) { return allocationProblem(x.allocator()); }));
      }, "Why the allocation refused the rotors, in words ('' if it did not).")
      .def("reset", [](C& c, const V3& p, const V3& v, const V4& q, const V3& w, const V3& pd,
                       const V3& vd, const V3& ad, S yaw) {
        return c.visit([&](auto& x) { return x.reset(makeState(p, v, q, w), makeSetpoint(pd, vd, ad, yaw)); });
      }, "p_W"_a, "v_W"_a, "q_WB"_a, "omega_B"_a, "p_d"_a, "v_d"_a, "a_d"_a, "yaw"_a)
      .def("restart_manoeuvre", [](C& c, const V3& p, const V3& v, const V4& q, const V3& w,
                                   const V3& pd, const V3& vd, const V3& ad, S yaw) {
        c.visit([&](auto& x) { x.restartManoeuvre(makeState(p, v, q, w), makeSetpoint(pd, vd, ad, yaw)); });
      }, "p_W"_a, "v_W"_a, "q_WB"_a, "omega_B"_a, "p_d"_a, "v_d"_a, "a_d"_a, "yaw"_a)
      .def("update", [](C& c, const V3& p, const V3& v, const V4& q, const V3& w, const V3& pd,
                        const V3& vd, const V3& ad, S yaw, S dt, bool position_tick,
                        bool position_valid, S position_age, bool attitude_valid) {
        pregme::MeasurementHealth<S> h;
        h.position_valid = position_valid;
        h.position_age = position_age;
        h.attitude_valid = attitude_valid;
        return c.visit([&](auto& x) {
          const auto& r = x.update(makeState(p, v, q, w), makeSetpoint(pd, vd, ad, yaw), dt, position_tick, h);
          return nb::make_tuple(VX(r.rotor_thrust), r.thrust, V3(r.torque), x.status().flags);
        });
      }, "p_W"_a, "v_W"_a, "q_WB"_a, "omega_B"_a, "p_d"_a, "v_d"_a, "a_d"_a, "yaw"_a, "dt"_a,
         "position_tick"_a, "position_valid"_a = true, "position_age"_a = 0.0,
         "attitude_valid"_a = true,
         "One attitude tick: (rotor_thrust (N,) N, thrust N, torque (3,) N·m, status flags). "
         "position_valid/position_age (s)/attitude_valid: the measurements' health (controller.hpp).")
      .def_prop_ro("status_flags", [](const C& c) { return c.visit([](const auto& x) { return x.status().flags; }); })
      .def_prop_ro("q0_guard_count", [](const C& c) { return c.visit([](const auto& x) { return x.status().q0_guard_count; }); })
      .def_prop_ro("invalid_count", [](const C& c) { return c.visit([](const auto& x) { return x.status().invalid_count; }); })
      .def_prop_ro("position_stale_count",
                   [](const C& c) { return c.visit([](const auto& x) { return x.status().position_stale_count; }); })
      .def_prop_ro("attitude_stale_count",
                   [](const C& c) { return c.visit([](const auto& x) { return x.status().attitude_stale_count; }); })
      .def("diagnostics", [](const C& c) { return c.visit([](const auto& x) { return diagnosticsDict(x); }); },
           "Internals of the last update, by name.")
      .def("log_values", [](const C& c) {
        return c.visit([](const auto& x) {
          const auto& d = x.diagnostics();
          return nb::make_tuple(d.rho_p, d.beta_p, d.delta_hat_v, d.delta_hat_w, d.rho_q, d.beta_q,
                                V3(d.q_err.template tail<3>()));
        });
      }, "(rho_p, beta_p, delta_hat_v, delta_hat_w, rho_q, beta_q, q_err_v): the flight log's subset, fast.");

  m.def("peak_beta_ddot", &pregme::peakBetaDdot<S>, "beta0"_a, "b"_a, "l"_a, "c"_a,
        "max over t >= 0 of |beta''(t)| for one axis (envelope.hpp).");
  m.def("limit_thrust_vector", [](const V3& T_vec, S tilt_max, S T_min, S T_max) {
    const auto r = pregme::limitThrustVector<S>(T_vec, tilt_max, T_min, T_max);
    return nb::make_tuple(V3(r.T_vec), r.tilt_limited, r.thrust_limited);
  }, "T_vec"_a, "tilt_max"_a, "T_min"_a, "T_max"_a,
  "(T_vec (3,), tilt_limited, thrust_limited): the thrust-vector limit of limits.hpp.");
  m.def("quat_from_rotation", &pregme::quatFromRotation<S>, "R"_a);
  m.def("rotation_from_quat", &pregme::rotationFromQuat<S>, "q"_a);
  m.def("desired_attitude", [](const V3& T_vec, S yaw, const M3& fallback, S min_thrust) {
    const auto d = pregme::desiredAttitude<S>(T_vec, yaw, fallback, min_thrust);
    return nb::make_tuple(d.R_d, d.thrust, d.zero_thrust, d.heading_singular);
  }, "T_vec"_a, "yaw"_a, "R_fallback"_a, "min_thrust"_a,
  "(R_d (3,3), T, zero_thrust, heading_singular).");
  m.def("attitude_error", [](const M3& R, const M3& R_d, const V3& w, const V3& w_d) {
    const auto a = pregme::attitudeError<S>(R, R_d, w, w_d);
    return nb::make_tuple(a.q_err, a.omega_err, a.Q, a.qv_dot, a.q0_dot);
  }, "R"_a, "R_d"_a, "omega"_a, "omega_d"_a, "(q_err (4,), omega_err (3,), Q (3,3), qv_dot, q0_dot).");
  m.def("attitude_drift", [](const M3& R, const M3& R_d, const V3& w, const V3& w_d,
                             const V3& w_d_dot, const M3& I) {
    const auto a = pregme::attitudeError<S>(R, R_d, w, w_d);
    return pregme::attitudeDrift<S>(a, w, w_d, w_d_dot, I, M3(I.inverse()));
  }, "R"_a, "R_d"_a, "omega"_a, "omega_d"_a, "omega_d_dot"_a, "inertia"_a, "The drift term f (3,).");
}
