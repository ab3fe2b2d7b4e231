// ns per full PreGME update (both ESOs, both laws, allocation), float and double.
//
// Usage: core_update_bench [updates]      (default 200000; prints one line per scalar type)
// Each update is one 250 Hz attitude tick on a varying state; every 5th and 2nd-of-5 tick also
// runs the 100 Hz position loop, as in flight. Under callgrind, run it twice with different
// counts and divide the difference of instructions by the difference of counts
// (benchmarks/core_callgrind.sh does this).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "pregme/controller.hpp"

namespace {

template <typename S>
pregme::ControllerParams<S> paperParams() {
  pregme::ControllerParams<S> p;
  p.mass = S(7.926);
  p.inertia.setZero();
  p.inertia.diagonal() << S(0.19), S(0.18), S(0.29);
  const S a = S(0.45 / std::sqrt(2.0));
  p.rotors.pos_B << a, a, S(0), -a, -a, S(0), a, -a, S(0), -a, a, S(0);
  p.rotors.spin << S(1), S(1), S(-1), S(-1);
  p.rotors.yaw_moment_coeff = S(0.016);
  p.rotors.thrust_min = S(0);
  p.rotors.thrust_max = S(38.9);
  p.position.envelope.rho0.setConstant(S(3));
  p.position.envelope.rho_inf.setConstant(S(0.05));
  p.position.alpha.setConstant(S(0.1));
  p.position.eps.setConstant(S(0.5));
  p.attitude.envelope.rho0.setConstant(S(0.4));
  p.attitude.envelope.rho_inf.setConstant(S(0.06));
  p.attitude.alpha.setConstant(S(1));
  p.attitude.eps.setConstant(S(0.25));
  p.attitude.K << S(12), S(12), S(10);
  p.attitude.Lambda << S(14), S(14), S(10);
  return p;
}

template <typename S>
double run(long n, const char* name) {
  pregme::PreGMEController<S> ctrl(paperParams<S>());
  pregme::VehicleState<S> x;
  pregme::Setpoint<S> sp;
  x.p_W << S(0), S(0), S(-1.5);
  sp.p_W << S(0.8), S(-0.8), S(-0.7);
  ctrl.reset(x, sp);
  const S dt = S(0.004);
  volatile S sink = S(0);
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < n; ++k) {
    const S s = std::sin(S(0.01) * S(k % 1000));
    x.p_W(0) = S(0.3) * s;
    x.v_W(1) = S(0.2) * s;
    x.q_WB << S(1), S(0.05) * s, S(-0.03) * s, S(0.02);
    x.omega_B << S(0.1) * s, S(-0.2) * s, S(0.05);
    const auto& r = ctrl.update(x, sp, dt, (k % 5 == 0) || (k % 5 == 2));
    sink = sink + r.rotor_thrust(0);
  }
  const auto t1 = std::chrono::steady_clock::now();
  const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / double(n);
  std::printf("%-6s %ld updates: %.1f ns/update (status %u, checksum %.3f)\n", name, n, ns,
              ctrl.status().flags, double(sink));
  return ns;
}

}  // namespace

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 200000;
  run<double>(n, "double");
  run<float>(n, "float");
  return 0;
}
