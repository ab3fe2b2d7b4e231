// Fuzz target for the PreGME controller core (pregme/controller.hpp), float and double.
//
// LLVMFuzzerTestOneInput decodes the bytes into parameter changes and a sequence of calls
// (configure, reset, restartManoeuvre, update with arbitrary state, setpoint, dt, position tick
// and measurement health). Every number can be anything: ordinary values, huge ones, denormals,
// ±0, ±inf, NaN, raw bit patterns. After every call it checks the contract:
//   * the command (rotor thrusts, T, τ) is finite, always;
//   * with valid parameters, each rotor thrust is inside [thrust_min, thrust_max];
//   * only defined status bits are set.
// A violation calls abort(), which the fuzzer (libFuzzer, or driver.cpp under g++) reports as a
// finding, like any AddressSanitizer / UndefinedBehaviorSanitizer error.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "paper_vehicle.hpp"  // cpp/tests/: the vehicle's numbers
#include "pregme/controller.hpp"

namespace {

using namespace pregme;

/// Reads typed values from the fuzzer's bytes; past the end everything reads as zero.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  bool flag() { return byte() & 1u; }
  /// Wild mode: numbers may be anything (see number()); tame mode: only plausible values.
  void setWild(bool wild) { wild_ = wild; }

  /// A number: in wild mode a selector byte picks raw bits, a special value, or a scaled small
  /// integer; in tame mode always the scaled small integer (int16 / 2^10 times the scale).
  double number(double scale) {
    const std::uint8_t sel = wild_ ? byte() : std::uint8_t(2);
    switch (sel % 8) {
      case 0: {  // raw IEEE bit pattern
        std::uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | byte();
        double v;
        std::memcpy(&v, &bits, sizeof v);
        return v;
      }
      case 1: {
        static const double special[] = {0.0, -0.0, std::numeric_limits<double>::quiet_NaN(),
                                         std::numeric_limits<double>::infinity(),
                                         -std::numeric_limits<double>::infinity(), 1e300, -1e300,
                                         1e-300, std::numeric_limits<double>::denorm_min(),
                                         std::numeric_limits<double>::max(), 1e38, -1e38, 3.5e38};
        return special[byte() % (sizeof special / sizeof special[0])];
      }
      default: {  // a plausible value: int16 / 2^10 times the scale
        const auto hi = byte(), lo = byte();
        const auto i = static_cast<std::int16_t>(static_cast<std::uint16_t>((hi << 8) | lo));
        return scale * double(i) / 1024.0;
      }
    }
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool wild_ = false;
};

template <typename S>
S num(Bytes& b, double scale) {
  return static_cast<S>(b.number(scale));  // double -> float of a huge value gives ±inf: fine
}

template <typename S>
Vec3<S> vec3(Bytes& b, double scale) {
  return Vec3<S>(num<S>(b, scale), num<S>(b, scale), num<S>(b, scale));
}

/// Some fields of the parameters replaced by fuzzed numbers (the rest stay valid).
template <typename S>
ControllerParams<S> fuzzedParams(Bytes& b) {
  ControllerParams<S> p = paper_vehicle::params<S>();
  // Change parameters in a quarter of the cases only (most then are invalid and the controller
  // only ever gives the hover command: the interesting paths need valid ones).
  const std::uint8_t which = (b.byte() & 3u) == 0 ? b.byte() : std::uint8_t(0);
  if (which & 1u) p.position.alpha = vec3<S>(b, 2.0);
  if (which & 2u) p.position.eps = vec3<S>(b, 1.0);
  if (which & 4u) p.attitude.alpha = vec3<S>(b, 2.0);
  if (which & 8u) p.attitude.eps = vec3<S>(b, 1.0);
  if (which & 16u) {
    p.position.K = vec3<S>(b, 20.0);
    p.attitude.Lambda = vec3<S>(b, 20.0);
  }
  if (which & 32u) {
    p.position.envelope.rho0 = vec3<S>(b, 4.0);
    p.position.envelope.c = vec3<S>(b, 10.0);
  }
  if (which & 64u) {
    p.motor_time_constant = num<S>(b, 0.1);
    p.max_position_age = num<S>(b, 0.2);
    p.omega_d_filter_s = num<S>(b, 0.05);
  }
  if (which & 128u) {
    p.mass = num<S>(b, 10.0);
    p.w = num<S>(b, 1.0);
    p.d = num<S>(b, 10.0);
    p.q0_min = num<S>(b, 0.5);
  }
  p.eso_compensation = b.flag();
  p.preset_trajectory = !b.flag();
  p.omega_d_feedforward = !b.flag();
  p.restart_attitude_on_manoeuvre = b.flag();
  p.gain = b.flag() ? ObserverGain::kLinear : ObserverGain::kVariable;
  return p;
}

template <typename S>
VehicleState<S> state(Bytes& b) {
  VehicleState<S> x;
  x.p_W = vec3<S>(b, 4.0);
  x.v_W = vec3<S>(b, 4.0);
  x.q_WB = Vec4<S>(num<S>(b, 1.0), num<S>(b, 1.0), num<S>(b, 1.0), num<S>(b, 1.0));
  x.omega_B = vec3<S>(b, 8.0);
  return x;
}

template <typename S>
Setpoint<S> setpoint(Bytes& b) {
  Setpoint<S> sp;
  sp.p_W = vec3<S>(b, 4.0);
  sp.v_W = vec3<S>(b, 2.0);
  sp.a_W = vec3<S>(b, 4.0);
  sp.yaw = num<S>(b, 4.0);
  return sp;
}

[[noreturn]] void finding(const char* what, double value) {
  std::fprintf(stderr, "core_fuzz finding: %s (value %g)\n", what, value);
  std::abort();
}

template <typename S>
void checkCommand(const PreGMEController<S>& c) {
  const AllocationResult<S>& r = c.lastCommand();
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(r.rotor_thrust(i))) finding("non-finite rotor thrust", double(r.rotor_thrust(i)));
  if (!std::isfinite(r.thrust)) finding("non-finite thrust", double(r.thrust));
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(r.torque(i))) finding("non-finite torque", double(r.torque(i)));
  if (c.paramsOk()) {
    const auto& rg = c.params().rotors;
    const S tol = S(1e-4) * (S(1) + rg.thrust_max);
    for (int i = 0; i < 4; ++i)
      if (r.rotor_thrust(i) < rg.thrust_min - tol || r.rotor_thrust(i) > rg.thrust_max + tol)
        finding("rotor thrust outside its limits", double(r.rotor_thrust(i)));
  }
  const std::uint32_t known = (1u << 15) - 1u;  // kStatusOk .. kPresetInfeasible (controller.hpp)
  if (c.status().flags & ~known) finding("undefined status bit", double(c.status().flags));
}

template <typename S>
void run(Bytes& b) {
  PreGMEController<S> c;
  b.setWild(b.flag());
  c.configure(fuzzedParams<S>(b));
  checkCommand(c);
  int calls = 0;
  while (!b.empty() && calls++ < 256) {
    const std::uint8_t op = b.byte();
    b.setWild((op >> 4) == 0);  // one call in 16 gets arbitrary numbers, the rest plausible ones
    switch (op % 16) {
      case 0:
        c.configure(fuzzedParams<S>(b));
        break;
      case 1:
      case 2:
        c.reset(state<S>(b), setpoint<S>(b));
        break;
      case 3:
        c.restartManoeuvre(state<S>(b), setpoint<S>(b));
        break;
      default: {
        const VehicleState<S> x = state<S>(b);
        const Setpoint<S> sp = setpoint<S>(b);
        const S dt = (b.byte() & 3u) ? S(0.004) : num<S>(b, 0.01);
        MeasurementHealth<S> h;
        const std::uint8_t hb = b.byte();
        h.position_valid = !(hb & 1u);
        h.attitude_valid = !(hb & 2u);
        h.position_age = (hb & 4u) ? num<S>(b, 0.2) : S(0.02);
        // Repeat the same input a few times: lets the observers and envelopes evolve.
        const int repeat = 1 + (hb >> 4);
        for (int k = 0; k < repeat; ++k) {
          c.update(x, sp, dt, (k + (hb >> 3)) % 3 == 0, h);
          checkCommand(c);
        }
        break;
      }
    }
    checkCommand(c);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Bytes b(data + 1, size - 1);
  if (data[0] & 1u) {
    run<float>(b);
  } else {
    run<double>(b);
  }
  return 0;
}
