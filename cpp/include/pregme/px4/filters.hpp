// pregme/px4/filters.hpp — the two discrete filters of the PX4 v1.13 cascade (also used by INDI).
//
//  * LowPass2p: 2nd-order Butterworth low-pass (Q = 1/√2), bilinear transform with frequency
//    pre-warping, K = tan(π f_c / f_s). PX4's math::LowPassFilter2p designs the same filter.
//    A cutoff <= 0 or >= f_s/2 disables it (output = input), as in PX4.
//  * BlockDerivative: raw difference (x_k - x_{k-1})/dt, then a first-order low-pass
//    y <- a d + (1 - a) y with a = b/(1 + b), b = 2π f_c dt; the first sample after a reset
//    outputs 0 (PX4's BlockDerivative, used for the velocity D term at MPC_VELD_LP).
//
// Both act element-wise on fixed-size vectors Eigen::Matrix<S, N, 1>. No heap, no exceptions.
// Conventions: see pregme/types.hpp.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace pregme::px4 {

template <typename S, int N>
class LowPass2p {
 public:
  using Vec = Eigen::Matrix<S, N, 1>;

  LowPass2p() { design(S(1), S(0)); reset(Vec::Zero()); }

  /// Design for sample rate fs [Hz] > 0 and cutoff fc [Hz]; keeps the state.
  void design(S fs, S fc) {
    fs_ = fs;
    fc_ = fc;
    enabled_ = fs > S(0) && fc > S(0) && fc < S(0.5) * fs;
    if (!enabled_) return;
    const S k = std::tan(S(M_PI) * fc / fs);
    const S sqrt2 = std::sqrt(S(2));
    const S p = k * k + sqrt2 * k + S(1);
    b0_ = k * k / p;
    b1_ = S(2) * b0_;
    b2_ = b0_;
    a1_ = S(2) * (k * k - S(1)) / p;
    a2_ = (k * k - sqrt2 * k + S(1)) / p;
  }

  /// Steady state at x0 (the DC gain is 1, so the output starts at x0).
  void reset(const Vec& x0) {
    x1_ = x2_ = y1_ = y2_ = x0;
  }

  /// One sample: y_k = b0 x_k + b1 x_{k-1} + b2 x_{k-2} - a1 y_{k-1} - a2 y_{k-2}.
  Vec apply(const Vec& x) {
    if (!enabled_) {
      y1_ = x;
      return x;
    }
    const Vec y = b0_ * x + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
    x2_ = x1_;
    x1_ = x;
    y2_ = y1_;
    y1_ = y;
    return y;
  }

  const Vec& output() const { return y1_; }
  S sampleRate() const { return fs_; }
  S cutoff() const { return fc_; }
  bool enabled() const { return enabled_; }

 private:
  S fs_{1}, fc_{0};
  bool enabled_{false};
  S b0_{1}, b1_{0}, b2_{0}, a1_{0}, a2_{0};
  Vec x1_, x2_, y1_, y2_;
};

template <typename S, int N>
class BlockDerivative {
 public:
  using Vec = Eigen::Matrix<S, N, 1>;

  explicit BlockDerivative(S cutoff_hz = S(5)) : fc_(cutoff_hz) { reset(); }

  void setCutoff(S cutoff_hz) { fc_ = cutoff_hz; }
  void reset() {
    initialized_ = false;
    prev_.setZero();
    y_.setZero();
  }

  /// Filtered derivative of x, dt seconds after the previous sample (dt > 0).
  Vec update(const Vec& x, S dt) {
    if (!initialized_ || !(dt > S(0))) {
      initialized_ = true;
      prev_ = x;
      y_.setZero();
      return y_;
    }
    const Vec d = (x - prev_) / dt;
    prev_ = x;
    const S b = S(2 * M_PI) * fc_ * dt;
    const S a = b / (S(1) + b);
    y_ = a * d + (S(1) - a) * y_;
    return y_;
  }

  const Vec& output() const { return y_; }

 private:
  S fc_;
  bool initialized_{false};
  Vec prev_, y_;
};

}  // namespace pregme::px4
