// ns per full PreGME update (both ESOs, both laws, allocation), float and double.
//
// Usage: core_update_bench [updates]      (default 200000; prints one line per scalar type)
// Each update is one 250 Hz attitude tick; ticks 0 and 2 of every 5 also run the 100 Hz
// position loop, as in flight. Under callgrind, run it twice with different
// counts and divide the difference of instructions by the difference of counts
// (benchmarks/core_callgrind.sh does this).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>

#include "paper_vehicle.hpp"  // cpp/tests/: the vehicle's numbers
#include "pregme/controller.hpp"

namespace {

template <typename S>
pregme::ControllerParams<S> paperParams() {
  pregme::ControllerParams<S> p = pregme::paper_vehicle::params<S>();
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

// A closed loop on a crude rigid body (semi-implicit Euler at the controller rate, hover
// start, setpoint 0.1 m away), so that the controller sees consistent, unsaturated states as in
// flight. Only the controller calls are timed (each one, minus the timer's own cost); under
// callgrind, controllerUpdate<S>'s inclusive count is the controller's alone.
// Not inlined, so that callgrind reports the controller's instructions under this name.
template <typename S>
__attribute__((noinline)) const pregme::AllocationResult<S>& controllerUpdate(
    pregme::PreGMEController<S>& ctrl, const pregme::VehicleState<S>& x, const pregme::Setpoint<S>& sp, S dt,
    bool position_tick) {
  return ctrl.update(x, sp, dt, position_tick);
}

template <typename S>
double run(long n, const char* name) {
  using Clock = std::chrono::steady_clock;
  pregme::PreGMEController<S> ctrl(paperParams<S>());
  pregme::VehicleState<S> x;
  pregme::Setpoint<S> sp;
  x.p_W << S(0), S(0), S(-1.5);
  sp.p_W << S(0.1), S(-0.1), S(-1.4);
  ctrl.reset(x, sp);
  const S dt = S(0.004);
  const pregme::Vec3<S> inertia = pregme::paper_vehicle::inertiaDiagonal<S>();
  double ns_total = 0, ns_timer = 0;
  std::uint32_t flags_seen = 0;
  for (long k = 0; k < n; ++k) {
    if (k % 4000 == 0) {  // a new setpoint every 16 s keeps the loop manoeuvring
      sp.p_W(0) = -sp.p_W(0);
      ctrl.restartManoeuvre(x, sp);
    }
    const auto t0 = Clock::now();
    const auto& r = controllerUpdate(ctrl, x, sp, dt, (k % 5 == 0) || (k % 5 == 2));
    const auto t1 = Clock::now();
    const auto t2 = Clock::now();
    ns_total += std::chrono::duration<double, std::nano>(t1 - t0).count();
    ns_timer += std::chrono::duration<double, std::nano>(t2 - t1).count();
    flags_seen |= ctrl.status().flags;
    // Plant: v' = g n − T R n/m, ω' = I⁻¹τ (no coupling, no gyroscopic term: a load generator).
    const pregme::Mat3<S> R = pregme::rotationFromQuat(x.q_WB);
    x.v_W += dt * (S(pregme::paper_vehicle::kGravity) * pregme::Vec3<S>::UnitZ() - (r.thrust / S(pregme::paper_vehicle::kMass)) * pregme::Vec3<S>(R.col(2)));
    x.p_W += dt * x.v_W;
    x.omega_B += dt * r.torque.cwiseQuotient(inertia);
    x.q_WB += dt * S(0.5) * pregme::quatMultiply(x.q_WB, pregme::Vec4<S>(S(0), x.omega_B(0), x.omega_B(1), x.omega_B(2)));
    x.q_WB.normalize();
  }
  const double ns = (ns_total - ns_timer) / double(n);
  std::printf("%-6s %ld updates: %.1f ns/update (timer cost %.1f ns subtracted; status bits seen 0x%x; |p - p_d| = %.3g m)\n",
              name, n, ns, ns_timer / double(n), flags_seen, double((x.p_W - sp.p_W).norm()));
  return ns;
}

}  // namespace

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 200000;
  run<double>(n, "double");
  run<float>(n, "float");
  return 0;
}
