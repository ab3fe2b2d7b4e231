// ns per update of pregme-flight (attitude tick; a position tick every 2.5th call, as 250/100 Hz),
// double and float. Prints its numbers; no assertions. Build: target flight_update_bench.
#include <chrono>
#include <cmath>
#include <cstdio>

#include "pregme/flight/controller.hpp"

template <typename S>
double nsPerUpdate(int n) {
  namespace fl = pregme::flight;
  fl::FlightParams<S> p;
  p.com_feedforward = true;  // the most expensive configuration: arm kinematics every position tick
  p.injection_protection = true;
  p.eso_height_gate = false;
  p.arm.total_mass = S(7.9);
  for (int j = 0; j < 6; ++j) { p.arm.mass[j] = S(0.3); p.arm.com[j] = pregme::Vec3<S>(S(0), S(0), S(0.05)); }
  fl::FlightController<S> c(p);
  fl::FlightState<S> x;
  x.p_W = pregme::Vec3<S>(S(0.1), S(0), S(-2));
  fl::FlightSetpoint<S> sp;
  sp.p_W = pregme::Vec3<S>(S(0), S(0), S(-2));
  c.reset(x, sp);
  S sink = S(0);
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    const S t = S(k) * S(0.004);
    x.omega_B = pregme::Vec3<S>(S(0.1) * std::sin(t), S(0.05) * std::cos(t), S(0));
    x.joint_pos(1) = S(0.5) * std::sin(S(3) * t);
    const auto& o = c.update(x, sp, S(0.004), (k * 2) % 5 < 2);
    sink += o.rotor_thrust(0);
  }
  const auto t1 = std::chrono::steady_clock::now();
  if (!std::isfinite(sink)) std::printf("non-finite output\n");
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / n;
}

int main() {
  const int n = 200000;
  std::printf("pregme-flight update, %d calls (40%% with a position tick):\n", n);
  std::printf("  double: %.0f ns/update\n", nsPerUpdate<double>(n));
  std::printf("  float:  %.0f ns/update\n", nsPerUpdate<float>(n));
  return 0;
}
