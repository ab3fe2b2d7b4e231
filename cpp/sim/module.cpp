// pregme._sim: the compiled trial loop (cpp/sim/trial.hpp) bound for pregme/sim/compiled.py.
// Glue only: unpack what the Python side prepared, hold its objects alive, release the GIL in run().
//
// The MuJoCo model and data are the Python plant's own (mujoco.MjModel/MjData._address): the loop
// steps exactly the model the Python runner would, with no second parse of the XML, and the Python
// side keeps using them for set-up and scripted events. That is only sound when this module was
// compiled against the same MuJoCo as the one loaded (the structs' layout changes between
// releases): mujoco_version() says which one, and compiled.py refuses on a mismatch.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>

#include <cstdint>
#include <string>
#include <vector>

#include "trial.hpp"

namespace nb = nanobind;
using namespace nb::literals;
namespace ps = pregme::sim;

namespace {

using Array = nb::ndarray<double, nb::c_contig, nb::device::cpu>;

double num(const nb::dict& c, const char* key) { return nb::cast<double>(c[key]); }
long integer(const nb::dict& c, const char* key) { return nb::cast<long>(c[key]); }

Array array(const nb::dict& c, const char* key) {
  Array a = nb::cast<Array>(c[key]);
  return a;
}

std::vector<double> vec(const nb::dict& c, const char* key) {
  Array a = array(c, key);
  return std::vector<double>(a.data(), a.data() + a.size());
}

template <std::size_t N>
std::array<double, N> fixed(const nb::dict& c, const char* key) {
  Array a = array(c, key);
  if (a.size() != N) throw nb::value_error((std::string(key) + ": expected " + std::to_string(N) + " numbers").c_str());
  std::array<double, N> out;
  for (std::size_t i = 0; i < N; ++i) out[i] = a.data()[i];
  return out;
}

/// ``n`` numbers (n known only at run time: N rotors, k joints) into a fixed array of capacity ``cap``.
void some(const nb::dict& c, const char* key, int n, int cap, double* out) {
  Array a = array(c, key);
  if (n < 0 || n > cap || static_cast<int>(a.size()) != n)
    throw nb::value_error((std::string(key) + ": expected " + std::to_string(n) + " numbers").c_str());
  for (int i = 0; i < n; ++i) out[i] = a.data()[i];
}

/// Likewise for indices.
void ints(const nb::dict& c, const char* key, int n, int cap, int* out) {
  Array a = array(c, key);
  if (n < 0 || n > cap || static_cast<int>(a.size()) != n)
    throw nb::value_error((std::string(key) + ": expected " + std::to_string(n) + " indices").c_str());
  for (int i = 0; i < n; ++i) out[i] = static_cast<int>(a.data()[i]);
}

/// The trial and the Python objects it points into (model, data, controller, arrays).
struct PyTrial {
  ps::Trial trial;
  std::vector<nb::object> keep;
};

void setup(PyTrial& self, nb::object model, nb::object data, const nb::dict& c, const nb::dict& series,
           const nb::list& object_series, nb::object controller) {
  ps::Trial& T = self.trial;
  self.keep = {model, data, controller};
  T.m = reinterpret_cast<const mjModel*>(nb::cast<std::uintptr_t>(model.attr("_address")));
  T.d = reinterpret_cast<mjData*>(nb::cast<std::uintptr_t>(data.attr("_address")));

  ps::PlantLayout& P = T.plant;
  const int nr = static_cast<int>(integer(c, "n_rotors")), nj = static_cast<int>(integer(c, "n_joints"));
  if (nr < 1 || nr > pregme::kMaxRotors || nj < 0 || nj > pregme::kMaxArmJoints)
    throw nb::value_error("n_rotors must be in [1, kMaxRotors] and n_joints in [0, kMaxArmJoints]");
  P.n_rotors = nr;
  P.n_joints = nj;
  constexpr int R = pregme::kMaxRotors, J = pregme::kMaxArmJoints;
  P.base_body = static_cast<int>(integer(c, "base_body"));
  P.ee_site = static_cast<int>(integer(c, "ee_site"));
  P.ee_body = static_cast<int>(integer(c, "ee_body"));
  ints(c, "qadr", nj, J, P.qadr);
  ints(c, "dadr", nj, J, P.dadr);
  ints(c, "rotor_ctrl", nr, R, P.rotor_ctrl);
  ints(c, "rotor_act", nr, R, P.rotor_act);
  ints(c, "rotor_actuator", nr, R, P.rotor_actuator);
  ints(c, "joint_ctrl", nj, J, P.joint_ctrl);
  ints(c, "ff_ctrl", nj, J, P.ff_ctrl);
  some(c, "kd", nj, J, P.kd);
  some(c, "jrange_lo", nj, J, P.jrange_lo);
  some(c, "jrange_hi", nj, J, P.jrange_hi);
  some(c, "thrust_lo", nr, R, P.thrust_lo);
  some(c, "thrust_hi", nr, R, P.thrust_hi);
  P.lag_asymmetric = nb::cast<bool>(c["lag_asymmetric"]);
  some(c, "tau_up_i", nr, R, P.tau_up_i);
  some(c, "tau_down_i", nr, R, P.tau_down_i);
  P.tilted = nb::cast<bool>(c["tilted"]);
  if (P.tilted) some(c, "axis_down", nr, R, P.axis_down);
  if (c.contains("fx_cmd")) {  // a plant profile's command path and servos (compiled.py _effects)
    ps::PlantEffects& F = T.fx;
    F.cmd = nb::cast<bool>(c["fx_cmd"]);
    some(c, "fx_gain0", nr, R, F.gain0.data());
    some(c, "fx_gain", nr, R, F.gain.data());
    F.battery0 = num(c, "fx_battery0");
    F.sag_per_s = num(c, "fx_sag_per_s");
    F.curve = num(c, "fx_curve");
    F.thrust_hover = num(c, "fx_thrust_hover");
    F.k_thrust = num(c, "fx_k_thrust");
    ints(c, "fx_gain_actuator", nr, R, F.gain_actuator);
    F.aero = nb::cast<bool>(c["fx_aero"]);
    if (F.aero) {
      F.rotor_drag = nb::cast<bool>(c["fx_rotor_drag"]);
      F.aero_t = num(c, "fx_aero_t");
      F.aero_period = num(c, "fx_aero_period");
      const auto rd = fixed<3>(c, "fx_rotor_drag_k");
      F.kd = rd[0];
      F.kz = rd[1];
      F.lever = rd[2];
      some(c, "fx_rotors_com", 3 * nr, 3 * R, F.rotors_com);
      const std::vector<double> fr = vec(c, "fx_frame");  // 2 per body: body, 1/2 rho C_d A
      for (std::size_t i = 0; i + 2 <= fr.size(); i += 2) F.frame.push_back({static_cast<int>(fr[i]), fr[i + 1]});
      const std::vector<double> pts = vec(c, "fx_dw_points");  // 6 per point: body, geom, offset (3), area
      for (std::size_t i = 0; i + 6 <= pts.size(); i += 6)
        F.dw_points.push_back({static_cast<int>(pts[i]), static_cast<int>(pts[i + 1]), {pts[i + 2], pts[i + 3], pts[i + 4]}, pts[i + 5]});
      for (double b : vec(c, "fx_bodies")) F.bodies.push_back(static_cast<int>(b));
      F.acc.assign(6 * F.bodies.size(), 0.0);
      some(c, "fx_dw_rotor", 3 * nr, 3 * R, F.dw_rotor);
      F.dw_qcoef = num(c, "fx_dw_qcoef");
      F.wake_r = num(c, "fx_wake_r");
      F.wake_edge = num(c, "fx_wake_edge");
      F.rotor_r2 = num(c, "fx_rotor_r2");
      F.vh_factor = num(c, "fx_vh_factor");
    }
    F.servo = nb::cast<bool>(c["fx_servo"]);
    F.servo_a = num(c, "fx_servo_a");
    F.servo_half = num(c, "fx_servo_half");
    some(c, "fx_servo_q", nj, J, F.servo_q);
    some(c, "fx_servo_qd", nj, J, F.servo_qd);
    some(c, "fx_servo_out", nj, J, F.servo_out);
  }
  P.mass_total = num(c, "mass_total");
  const auto I = fixed<9>(c, "inertia"), Ii = fixed<9>(c, "inertia_inv");
  for (int i = 0; i < 9; ++i) {
    P.inertia[i] = I[i];
    P.inertia_inv[i] = Ii[i];
  }
  some(c, "torque_map", 3 * nr, 3 * R, P.torque_map);
  for (double g : vec(c, "floor_geom")) P.floor_geom.push_back(g != 0.0);
  for (double g : vec(c, "vehicle_geom")) P.vehicle_geom.push_back(g != 0.0);
  for (double b : vec(c, "object_root_body")) P.object_root_body.push_back(static_cast<int>(b));
  if (static_cast<int>(P.floor_geom.size()) != T.m->ngeom || static_cast<int>(P.vehicle_geom.size()) != T.m->ngeom)
    throw nb::value_error("floor_geom/vehicle_geom: one entry per geom of the model");

  T.limits.crash_height_m = num(c, "crash_height_m");
  T.limits.cos_tilt_min = num(c, "cos_tilt_min");
  T.limits.max_rate = num(c, "max_rate_rad_s");
  T.limits.flyaway_err_m = num(c, "flyaway_err_m");

  ps::Schedule& S = T.sched;
  S.dt = num(c, "dt");
  S.n_steps = integer(c, "n_steps");
  S.arm_div = static_cast<int>(integer(c, "arm_div"));
  S.imu_div = static_cast<int>(integer(c, "imu_div"));
  S.ctrl_div = static_cast<int>(integer(c, "ctrl_div"));
  S.rec_div = static_cast<int>(integer(c, "rec_div"));
  S.yaw = num(c, "yaw");
  S.manoeuvres = vec(c, "manoeuvres");
  T.k_event = integer(c, "k_event");

  // Trajectory: one row of 14 numbers per segment (compiled.py _trajectory_rows).
  const std::vector<double> seg = vec(c, "segments");
  if (seg.size() % 14 != 0) throw nb::value_error("segments: rows of 14 numbers");
  for (std::size_t r = 0; r < seg.size(); r += 14) {
    ps::Segment s;
    const double* x = seg.data() + r;
    s.kind = static_cast<int>(x[0]);
    s.start = {x[1], x[2], x[3]};
    s.vec = {x[4], x[5], x[6]};
    s.a = x[7];
    s.b = x[8];
    s.c = x[9];
    s.warp = {x[10], x[11], x[12], x[13]};
    T.traj.segments.push_back(s);
  }
  T.traj.starts = vec(c, "segment_starts");
  T.traj.final_p = fixed<3>(c, "final_p");
  if (T.traj.segments.empty() || T.traj.starts.size() != T.traj.segments.size() + 1)
    throw nb::value_error("segment_starts: one more than the segments");

  // Arm schedule: per phase its start, then profiles as (offset k, ramp, n_terms, terms 4 each).
  T.arm.starts = vec(c, "arm_starts");
  T.arm.shift = num(c, "arm_shift");
  const std::vector<double> prof = vec(c, "arm_profiles");
  std::size_t i = 0;
  while (i < prof.size()) {
    ps::ArmProfile p;
    p.n_joints = nj;
    if (i + nj + 2 > prof.size()) throw nb::value_error("arm_profiles: a profile is cut short");
    for (int j = 0; j < nj; ++j) p.q_offset[j] = prof[i + j];
    p.ramp_s = prof[i + nj];
    const int n = static_cast<int>(prof[i + nj + 1]);
    i += nj + 2;
    if (i + 4 * static_cast<std::size_t>(n) > prof.size()) throw nb::value_error("arm_profiles: terms cut short");
    for (int t = 0; t < n; ++t, i += 4) {
      const int joint = static_cast<int>(prof[i]);
      if (joint < 0 || joint >= nj) throw nb::value_error("arm_profiles: a term's joint is not one of the arm's");
      p.terms.push_back({joint, prof[i + 1], prof[i + 2], prof[i + 3]});
    }
    T.arm.profiles.push_back(p);
  }
  if (T.arm.profiles.size() != T.arm.starts.size() || T.arm.profiles.empty())
    throw nb::value_error("arm_profiles: one per arm phase");

  // Sensors and estimator, their state after the Python set-up, and their pre-drawn streams.
  ps::Mocap& M = T.mocap;
  for (double k : vec(c, "mocap_step")) M.capture_step.push_back(static_cast<long>(k));
  for (double x : vec(c, "mocap_dropped")) M.dropped.push_back(x != 0.0);
  M.arrival = vec(c, "mocap_arrival");
  M.noise = vec(c, "mocap_noise");
  if (M.dropped.size() != M.capture_step.size() || M.arrival.size() != M.capture_step.size() ||
      M.noise.size() != 3 * M.capture_step.size())
    throw nb::value_error("mocap schedule: one step, drop flag, arrival and 3 noise values per capture");
  M.max_age_s = num(c, "mocap_max_age_s");
  M.latest.stamp = num(c, "mocap_latest_stamp");
  M.latest.arrival = num(c, "mocap_latest_arrival");
  M.latest.p = fixed<3>(c, "mocap_latest_p");

  ps::Imu& U = T.imu;
  Array imu_rows = array(c, "imu_rows");
  self.keep.push_back(c["imu_rows"]);
  U.rows = imu_rows.data();
  U.n_rows = imu_rows.size() / 9;
  U.gyro_sd = num(c, "gyro_sd");
  U.accel_sd = num(c, "accel_sd");
  U.att_phi = num(c, "att_phi");
  U.att_drive = num(c, "att_drive");
  U.gyro_bias = fixed<3>(c, "gyro_bias");
  U.att_err = fixed<3>(c, "att_err");
  U.gyro = fixed<3>(c, "imu_gyro");
  U.accel = fixed<3>(c, "imu_accel");
  U.q = fixed<4>(c, "imu_q");
  U.stamp = num(c, "imu_stamp");
  if (c.contains("imu_vib")) {
    self.keep.push_back(c["imu_vib"]);
    Array v = array(c, "imu_vib");
    U.vib = v.data();
    U.n_vib = v.size() / 6;
  }

  ps::Encoders& E = T.enc;
  Array enc_rows = array(c, "enc_rows");
  self.keep.push_back(c["enc_rows"]);
  E.rows = enc_rows.data();
  E.n_joints = nj;
  E.n_rows = nj > 0 ? enc_rows.size() / (2 * static_cast<std::size_t>(nj)) : 0;
  E.pos_sd = num(c, "joint_pos_sd");
  E.vel_sd = num(c, "joint_vel_sd");

  ps::VelocityEstimator& V = T.est;
  V.q_acc = num(c, "est_q_acc");
  V.r_pos = num(c, "est_r_pos");
  V.delay_s = num(c, "est_delay_s");
  V.g_n = fixed<3>(c, "est_g_n");
  V.t_fused = num(c, "est_t_fused");
  V.t_state = num(c, "est_t_state");
  V.t_imu = num(c, "est_t_imu");
  V.p = fixed<3>(c, "est_p");
  V.v = fixed<3>(c, "est_v");
  const auto Pc = fixed<3>(c, "est_P");
  for (int j = 0; j < 3; ++j) V.P[j] = Pc[j];
  V.p_W = fixed<3>(c, "est_p_W");
  V.v_W = fixed<3>(c, "est_v_W");
  if (nb::cast<long>(c["est_buffered"]) != 0) throw nb::value_error("the estimator must start with an empty buffer");

  // Faults in flight, tabulated (compiled.py _fault_tables); absent without faults.
  if (c.contains("fault_tick")) {
    for (const char* key : {"fault_tick", "imu_burst", "fault_record"}) self.keep.push_back(c[key]);
    Array ft = array(c, "fault_tick"), ib = array(c, "imu_burst"), fr = array(c, "fault_record");
    T.fault_tick = ft.data();
    T.n_fault_tick = ft.size() / static_cast<std::size_t>(T.faultTickWidth());
    T.imu_burst = ib.size() ? ib.data() : nullptr;
    T.n_imu_burst = ib.size() / ps::Trial::kBurstWidth;
    T.fault_record = fr.data();
    T.n_fault_record = fr.size();
  }

  // The sensors of the first command (those the controller was reset with).
  ps::Sensors& s0 = T.sd;
  s0.t = 0.0;
  s0.p_W = M.latest.p;
  s0.v_W = V.v_W;
  s0.q_WB = U.q;
  s0.omega_B = U.gyro;
  s0.accel_B = U.accel;
  ps::JointVec jp0{}, jv0{};
  some(c, "joint_pos0", nj, J, jp0.data());
  some(c, "joint_vel0", nj, J, jv0.data());
  s0.setJoints(jp0.data(), jv0.data(), nj);
  s0.mocap_stamp = M.latest.stamp;
  s0.mocap_new = true;
  s0.mocap_valid = M.valid(0.0);
  s0.imu_valid = c.contains("imu_valid0") ? nb::cast<bool>(c["imu_valid0"]) : true;
  some(c, "joint_ref0", nj, J, T.joint_ref.data());

  // Series to fill (row-major float64, rows preallocated).
  for (int k = 0; k < 34; ++k) {
    const char* name = ps::Trial::kSeriesNames[k];
    if (!series.contains(name)) throw nb::value_error((std::string("series: missing ") + name).c_str());
    nb::object o = series[name];
    Array a = nb::cast<Array>(o);
    self.keep.push_back(o);
    T.series[k].width = a.ndim() == 1 ? 1 : static_cast<int>(a.shape(1));
    T.series[k].data = T.series[k].width > 0 ? a.data() : nullptr;  // k = 0 joints: nothing to write
    if (T.series[k].width != T.seriesWidth(k))
      throw nb::value_error((std::string("series ") + name + ": wrong row width").c_str());
    const long rows = static_cast<long>(a.shape(0));
    if (k > 0 && rows != T.n_rec) throw nb::value_error((std::string("series ") + name + ": rows differ from t's").c_str());
    T.n_rec = rows;
  }
  for (nb::handle h : object_series) {
    Array a = nb::cast<Array>(h);
    if (static_cast<long>(a.shape(0)) != T.n_rec) throw nb::value_error("object_series: rows differ from t's");
    self.keep.push_back(nb::borrow(h));
    T.object_series.push_back({a.data(), a.ndim() == 1 ? 1 : static_cast<int>(a.shape(1))});
    const int expected[3] = {3, 4, 1};  // p, q, held
    if (T.object_series.back().width != expected[(T.object_series.size() - 1) % 3])
      throw nb::value_error("object_series: p (3), q (4) and held (1) of every object");
  }
  if (T.object_series.size() != 3 * P.object_root_body.size())
    throw nb::value_error("object_series: p, q and held of every object");

  // The controller: its core object (held by the Python adapter), called directly.
  const std::string kind = nb::cast<std::string>(c["controller_kind"]);
  ps::EscCurve esc;
  esc.thrust_min = num(c, "esc_thrust_min");
  esc.thrust_max = num(c, "esc_thrust_max");
  esc.has_ratio = nb::cast<bool>(c["esc_has_ratio"]);
  esc.omega_min_ratio = num(c, "esc_ratio");
  if (kind == "pregme") {
    T.ctrl = ps::makePreGMETrial(nb::cast<ps::AnyPreGME&>(controller));
  } else if (kind == "px4") {
    T.ctrl = ps::makePx4Trial(nb::cast<ps::AnyCascade&>(controller), esc, vec(c, "wrench"), vec(c, "last_thrust"));
  } else if (kind == "indi") {
    T.ctrl = ps::makeIndiTrial(nb::cast<ps::AnyIndi&>(controller));
  } else if (kind == "flight") {
    ps::FlightAdapterState st;
    st.yaw_prev = num(c, "flight_yaw_prev");
    st.yaw_rate = num(c, "flight_yaw_rate");
    st.t_pos = num(c, "flight_t_pos");
    T.ctrl = ps::makeFlightTrial(nb::cast<ps::AnyFlight&>(controller), esc, vec(c, "wrench"), st,
                                 vec(c, "flight_joints_last"), vec(c, "last_thrust"));
  } else {
    throw nb::value_error(("controller_kind=" + kind + " is not known; valid: pregme, px4, indi, flight").c_str());
  }
  T.prepare();
}

}  // namespace

NB_MODULE(_sim, m) {
  m.doc() = "The closed-loop trial in compiled code (pregme.sim.compiled drives it)";
  m.def("mujoco_version", []() { return mjVERSION_HEADER; },
        "The MuJoCo version this module was compiled against (mujoco.h's mjVERSION_HEADER).");
  m.def("mujoco_loaded_version", []() { return mj_version(); },
        "The version of the MuJoCo library this module runs with (mj_version()).");

  m.attr("max_rotors") = pregme::kMaxRotors;  // the loop's fixed arrays (types.hpp)
  m.attr("max_arm_joints") = pregme::kMaxArmJoints;

  nb::class_<PyTrial>(m, "Trial")
      .def(nb::init<>())
      .def("setup", &setup, "model"_a, "data"_a, "config"_a, "series"_a, "object_series"_a, "controller"_a,
           "Point the loop at the plant's MjModel/MjData, the prepared streams, the series and the controller core.")
      .def("start", [](PyTrial& s) { return s.trial.start(); }, nb::call_guard<nb::gil_scoped_release>(),
           "The first command and the first record; returns a stop code (0: going on).")
      .def("run", [](PyTrial& s) { return s.trial.run(); }, nb::call_guard<nb::gil_scoped_release>(),
           "Fly (GIL released) until the end, a stop, or the next scripted event; returns the stop code.")
      .def("set_event", [](PyTrial& s, long k_event, int held_object) {
             s.trial.k_event = k_event;
             s.trial.held_object = held_object;
           }, "k_event"_a, "held_object"_a)
      .def("set_fault_event", [](PyTrial& s, long k_fault_event, int held_object) {
             s.trial.k_fault_event = k_fault_event;
             s.trial.held_object = held_object;
           }, "k_fault_event"_a, "held_object"_a,
           "The controller tick of the next payload fault (a grasp or release done in Python) and what is held.")
      .def_prop_ro("k", [](const PyTrial& s) { return s.trial.k; })
      .def_prop_ro("i_rec", [](const PyTrial& s) { return s.trial.i_rec; })
      .def_prop_ro("t_stop", [](const PyTrial& s) { return s.trial.t_stop; })
      .def_prop_ro("value", [](const PyTrial& s) { return s.trial.value; })
      .def_prop_ro("index", [](const PyTrial& s) { return s.trial.index; })
      .def_prop_ro("bad_thrust", [](const PyTrial& s) {
        const auto& f = s.trial.bad_thrust;
        nb::list out;
        for (int i = 0; i < s.trial.plant.n_rotors; ++i) out.append(f[i]);
        return out;
      })
      .def_prop_ro("mocap_captures", [](const PyTrial& s) { return static_cast<long>(s.trial.mocap.next); })
      .def_prop_ro("joint_ref", [](const PyTrial& s) {
        const auto& q = s.trial.joint_ref;
        nb::list out;
        for (int j = 0; j < s.trial.plant.n_joints; ++j) out.append(q[j]);
        return out;
      });
}
