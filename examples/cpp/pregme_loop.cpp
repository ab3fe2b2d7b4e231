// The PreGME controller in your own loop: configure once, reset at take-over, then one update()
// per attitude tick with your estimator's state; send the rotor thrusts to your mixer/ESCs.
// Conventions (pregme/types.hpp): world NED, body FRD, q_WB scalar-first, SI units, rotors in
// PX4 quad-X order. float here, as on a flight controller; double works the same.
//
// This program hovers the paper's vehicle at rest on its setpoint for one second, then loses the
// motion capture for a moment, and prints what the controller commands (exit 0 if the rotors
// carry the weight and the dropout is flagged).
#include <cmath>
#include <cstdio>

#include "pregme/controller.hpp"

int main() {
  using S = float;
  using pregme::Vec3;

  pregme::ControllerParams<S> p;
  // The vehicle (the simulated paper vehicle; put yours here).
  p.mass = 7.929f;                                                // base + arm + gripper, kg
  p.gravity = 9.81f;
  p.inertia = Vec3<S>(0.1922f, 0.1895f, 0.3054f).asDiagonal();    // base, kg·m²
  const S r = 0.3182f, h = -0.0693f;                              // rotor positions, FRD, m
  p.rotors.pos_B << r, r, h, -r, -r, h, r, -r, h, -r, r, h;
  p.rotors.spin << 1, 1, -1, -1;                                  // +1 CCW seen from above
  p.rotors.yaw_moment_coeff = 0.025f;                             // drag torque per thrust, m
  p.rotors.thrust_min = 0.0f;
  p.rotors.thrust_max = 41.3f;                                    // per rotor, N
  // The paper's parameters (the "paper" preset of src/pregme/control/config.py).
  p.position.envelope.rho0.setConstant(3.0f);
  p.position.envelope.rho_inf.setConstant(0.05f);
  p.position.alpha.setConstant(0.1f);
  p.position.eps.setConstant(0.5f);
  p.position.K.setConstant(3.0f);
  p.position.Lambda.setConstant(3.0f);
  p.attitude.envelope.rho0.setConstant(0.4f);
  p.attitude.envelope.rho_inf.setConstant(0.06f);
  p.attitude.alpha.setConstant(1.0f);
  p.attitude.eps.setConstant(0.25f);
  p.attitude.K = Vec3<S>(12.0f, 12.0f, 10.0f);
  p.attitude.Lambda = Vec3<S>(14.0f, 14.0f, 10.0f);
  p.w = 0.5f;
  p.d = 5.0f;

  pregme::PreGMEController<S> ctrl;
  if (!ctrl.configure(p)) {
    std::fprintf(stderr, "configure: parameters out of range (see ControllerParams::valid)\n");
    return 2;
  }
  pregme::VehicleState<S> x;  // from your estimator: at rest, 1.5 m up
  x.p_W = Vec3<S>(0.0f, 0.0f, -1.5f);
  pregme::Setpoint<S> sp;
  sp.p_W = x.p_W;
  ctrl.reset(x, sp);

  const S dt = 1.0f / 250.0f;  // attitude rate; the position loop runs on each new mocap sample
  int mocap_frame = 0;
  bool weight_carried = false, dropout_flagged = false;
  for (int k = 1; k <= 300; ++k) {
    const int frame = k * 100 / 250;  // a 100 Hz motion capture
    const bool new_sample = frame != mocap_frame;
    mocap_frame = frame;
    pregme::MeasurementHealth<S> health;
    health.position_valid = k <= 250 || k > 275;  // 0.1 s without motion capture after 1 s
    const auto& cmd = ctrl.update(x, sp, dt, new_sample && health.position_valid, health);
    if (k == 250) {
      const S sum = cmd.rotor_thrust.sum();
      weight_carried = std::abs(sum - p.mass * p.gravity) < 1e-3f * p.mass * p.gravity;
      std::printf("t = %.3f s  rotor thrust [N] %.3f %.3f %.3f %.3f  (sum %.3f, weight %.3f)\n", k * dt,
                  cmd.rotor_thrust(0), cmd.rotor_thrust(1), cmd.rotor_thrust(2), cmd.rotor_thrust(3), sum,
                  p.mass * p.gravity);
    }
    if (k == 260) {
      dropout_flagged = (ctrl.status().flags & pregme::kPositionStale) != 0;
      std::printf("t = %.3f s  motion capture lost: status flags 0x%x (kPositionStale %s)\n", k * dt,
                  static_cast<unsigned>(ctrl.status().flags), dropout_flagged ? "set" : "NOT set");
    }
  }
  return weight_carried && dropout_flagged ? 0 : 1;
}
