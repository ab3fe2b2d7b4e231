// Cost per update of each C++ controller: PreGME (paper preset), PX4 v1.13 cascade, INDI.
//
//   baselines_bench [pregme|px4|indi|all] [updates]      (default: all, 200000)
//
// Each controller is fed the same precomputed, deterministic input sequence (a vehicle circling
// with a swaying attitude and noisy-looking gyro), called the way the simulator calls it:
// PreGME at 250 Hz with a position tick on each 100 Hz sample, PX4 at 1 kHz (its position loop on
// each 100 Hz sample), INDI at 500 Hz: the adapters' default rates. Prints ns per update (wall clock, best of 5 repeats) and
// ns per simulated second (ns/update × the controller's rate). For instruction counts that do not
// depend on the machine's load, run benchmarks/baselines_callgrind.sh, which uses this binary.
// Build: cmake -S . -B build/bench -G Ninja -DCMAKE_BUILD_TYPE=Release -DPREGME_BUILD_TESTS=ON
//        -DPREGME_BUILD_PYTHON=OFF && cmake --build build/bench --target baselines_bench
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "pregme/controller.hpp"
#include "pregme/indi.hpp"
#include "pregme/math.hpp"
#include "pregme/px4/cascade.hpp"

using S = double;
using V3 = pregme::Vec3<S>;
using V4 = pregme::Vec4<S>;
namespace px4 = pregme::px4;

namespace {
// The simulated vehicle's nominal numbers (src/pregme/models/vehicle_paper.toml via VehicleInfo).
constexpr S kMass = 7.929, kG = 9.81, kTmax = 41.3, kKappa = 0.025, kTau = 0.05;
const S kArm = 0.3182, kRotorZ = -0.0693;

struct Sample {
  V3 p, v, w, acc;
  V4 q;
  V3 p_sp;
};

std::vector<Sample> makeInputs(int n, S dt) {
  std::vector<Sample> xs(n);
  for (int k = 0; k < n; ++k) {
    const S t = k * dt;
    Sample& s = xs[k];
    s.p = V3(1.5 * std::cos(0.39 * t), 1.5 * std::sin(0.39 * t), -1.5 + 0.05 * std::sin(1.3 * t));
    s.v = V3(-0.585 * std::sin(0.39 * t), 0.585 * std::cos(0.39 * t), 0.065 * std::cos(1.3 * t));
    const V3 tilt(0.05 * std::sin(6.0 * t), 0.04 * std::cos(5.0 * t), 0.01 * std::sin(t));
    const S a = tilt.norm();
    const V3 ax = tilt / a;
    s.q = V4(std::cos(a / 2), ax(0) * std::sin(a / 2), ax(1) * std::sin(a / 2), ax(2) * std::sin(a / 2));
    s.w = V3(0.3 * std::cos(6.0 * t) + 0.01 * std::sin(97.0 * t), -0.2 * std::sin(5.0 * t), 0.01 * std::cos(t));
    s.acc = V3(0.2 * std::sin(3.0 * t), -0.1 * std::cos(2.0 * t), -kG + 0.3 * std::sin(1.3 * t));
    s.p_sp = V3(1.5 * std::cos(0.39 * t + 0.02), 1.5 * std::sin(0.39 * t + 0.02), -1.5);
  }
  return xs;
}

pregme::ControllerParams<S> pregmeParams() {
  pregme::ControllerParams<S> p;
  p.mass = kMass;
  p.inertia = V3(0.1922, 0.1895, 0.3054).asDiagonal();
  p.gravity = kG;
  p.rotors.pos_B << kArm, kArm, kRotorZ, -kArm, -kArm, kRotorZ, kArm, -kArm, kRotorZ, -kArm, kArm, kRotorZ;
  p.rotors.yaw_moment_coeff = kKappa;
  p.rotors.thrust_min = 0;
  p.rotors.thrust_max = kTmax;
  // The paper preset (DESIGN.md).
  p.position.envelope.rho0 = V3::Constant(3); p.position.envelope.rho_inf = V3::Constant(0.05);
  p.position.envelope.l = V3::Constant(1); p.position.envelope.c = V3::Constant(5);
  p.position.alpha = V3::Constant(0.1); p.position.eps = V3::Constant(0.5);
  p.position.K = V3::Constant(3); p.position.Lambda = V3::Constant(3);
  p.attitude.envelope.rho0 = V3::Constant(0.4); p.attitude.envelope.rho_inf = V3::Constant(0.06);
  p.attitude.envelope.l = V3::Constant(1); p.attitude.envelope.c = V3::Constant(5);
  p.attitude.alpha = V3::Constant(1); p.attitude.eps = V3::Constant(0.25);
  p.attitude.K = V3(12, 12, 10); p.attitude.Lambda = V3(14, 14, 10);
  p.w = 0.5; p.d = 5;
  p.min_thrust = 1e-3 * kMass * kG;
  return p;
}

pregme::IndiParams<S> indiParams() {
  pregme::IndiParams<S> p;
  p.mass = kMass;
  p.inertia = V3(0.1922, 0.1895, 0.3054).asDiagonal();
  p.rotor_pos << kArm, kArm, kRotorZ, -kArm, -kArm, kRotorZ, kArm, -kArm, kRotorZ, -kArm, kArm, kRotorZ;
  p.yaw_moment_coeff = kKappa;
  p.thrust_max = kTmax;
  p.motor_time_constant = kTau;
  p.gravity = kG;
  return p;
}

px4::CascadeParams<S> px4Params() {
  px4::CascadeParams<S> p;  // v1.13 defaults; rate gains rescaled as src/pregme/controllers/px4.py does
  p.position.hover_thrust = kMass * kG / (4 * kTmax);
  // b = angular acceleration per unit command: 4·0.707·|x or y|·T_max / I, 4·κ·T_max / I_zz.
  const V3 b(4 * 0.707107 * kArm * kTmax / 0.1922, 4 * 0.707107 * kArm * kTmax / 0.1895,
             4 * kKappa * kTmax / 0.3054);
  const V3 scale = V3(130.0, 120.0, 40.3).cwiseQuotient(b);
  p.rate.p = p.rate.p.cwiseProduct(scale);
  p.rate.i = p.rate.i.cwiseProduct(scale);
  p.rate.d = p.rate.d.cwiseProduct(scale);
  p.rate_loop_hz = 1000;
  return p;
}

volatile S g_sink = 0;  // keeps the results alive

double runPregme(const std::vector<Sample>& xs, int n) {
  pregme::PreGMEController<S> c(pregmeParams());
  pregme::VehicleState<S> x;
  pregme::Setpoint<S> sp;
  x.p_W = xs[0].p; x.v_W = xs[0].v; x.q_WB = xs[0].q; x.omega_B = xs[0].w; sp.p_W = xs[0].p_sp;
  c.reset(x, sp);
  S acc = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    const Sample& s = xs[k % xs.size()];
    x.p_W = s.p; x.v_W = s.v; x.q_WB = s.q; x.omega_B = s.w; sp.p_W = s.p_sp;
    const bool position_tick = (2 * k) % 5 < 2;  // 100 Hz out of 250 Hz
    acc += c.update(x, sp, 0.004, position_tick).rotor_thrust(0);
  }
  const auto t1 = std::chrono::steady_clock::now();
  g_sink = g_sink + acc;
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / n;
}

double runPx4(const std::vector<Sample>& xs, int n) {
  px4::Cascade<S> c(px4Params());
  px4::CascadeInput<S> in;
  in.pos = xs[0].p; in.vel = xs[0].v; in.q = xs[0].q; in.gyro = xs[0].w; in.pos_sp = xs[0].p_sp;
  c.reset(in);
  S acc = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    const Sample& s = xs[k % xs.size()];
    in.pos = s.p; in.vel = s.v; in.q = s.q; in.gyro = s.w; in.pos_sp = s.p_sp;
    in.position_new = k % 10 == 0;
    acc += c.update(in, 0.001).motors(0);
  }
  const auto t1 = std::chrono::steady_clock::now();
  g_sink = g_sink + acc;
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / n;
}

double runIndi(const std::vector<Sample>& xs, int n) {
  pregme::Indi<S> c(indiParams());
  pregme::IndiInput<S> in;
  in.pos = xs[0].p; in.vel = xs[0].v; in.q = xs[0].q; in.gyro = xs[0].w; in.accel = xs[0].acc;
  in.pos_sp = xs[0].p_sp;
  c.reset(in, V4::Constant(kMass * kG / 4));
  S acc = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    const Sample& s = xs[k % xs.size()];
    in.pos = s.p; in.vel = s.v; in.q = s.q; in.gyro = s.w; in.accel = s.acc; in.pos_sp = s.p_sp;
    acc += c.update(in, 0.002).rotor_thrust(0);
  }
  const auto t1 = std::chrono::steady_clock::now();
  g_sink = g_sink + acc;
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / n;
}
}  // namespace

int main(int argc, char** argv) {
  const char* which = argc > 1 ? argv[1] : "all";
  const int n = argc > 2 ? std::atoi(argv[2]) : 200000;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 5;
  if (n <= 0 || repeats <= 0) {
    std::fprintf(stderr, "usage: %s [pregme|px4|indi|all] [updates > 0] [repeats > 0]\n", argv[0]);
    return 2;
  }
  const std::vector<Sample> xs = makeInputs(5000, 0.002);
  struct Entry { const char* name; double (*run)(const std::vector<Sample>&, int); double rate_hz; };
  const Entry entries[] = {{"pregme", runPregme, 250}, {"px4", runPx4, 1000}, {"indi", runIndi, 500}};
  bool any = false;
  std::printf("%-8s %12s %10s %18s\n", "ctrl", "updates", "ns/update", "us/simulated s");
  for (const Entry& e : entries) {
    if (std::strcmp(which, "all") != 0 && std::strcmp(which, e.name) != 0) continue;
    any = true;
    double best = 1e300;
    for (int r = 0; r < repeats; ++r) best = std::min(best, e.run(xs, n));
    std::printf("%-8s %12d %10.1f %18.1f\n", e.name, n, best, best * e.rate_hz / 1000.0);
  }
  if (!any) {
    std::fprintf(stderr, "unknown controller %s (pregme, px4, indi, all)\n", which);
    return 2;
  }
  return 0;
}
