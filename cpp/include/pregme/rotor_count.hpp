// pregme/rotor_count.hpp — one object holding a controller built for any of the rotor counts the
// bindings and the compiled loop accept (N = 4, 6 or 8; types.hpp kMaxRotors), chosen at run time
// from the vehicle's rotor layout. Each controller is a template on N (its fixed-size Eigen types
// stay fixed-size, no heap); this is a std::variant of its three instantiations, so a Python
// class (cpp/bindings) and the compiled trial loop (cpp/sim/controllers.hpp) can share one object
// whatever N the vehicle has. C must expose `static constexpr int kRotors`.
#pragma once

#include <type_traits>
#include <variant>

#include "pregme/types.hpp"

namespace pregme {

/// The rotor counts every controller is instantiated for.
inline constexpr bool rotorCountSupported(int n) { return n == 4 || n == 6 || n == 8; }

template <template <typename, int> class C, typename S>
class AnyRotorCount {
 public:
  using Variant = std::variant<C<S, 4>, C<S, 6>, C<S, 8>>;

  /// The rotor count of the held controller.
  int rotors() const {
    return std::visit([](const auto& c) { return std::decay_t<decltype(c)>::kRotors; }, v_);
  }

  /// Replace the held controller by C<S, N>(args...).
  template <int N, class... Args>
  C<S, N>& emplace(Args&&... args) {
    static_assert(rotorCountSupported(N), "N must be 4, 6 or 8");
    return v_.template emplace<C<S, N>>(static_cast<Args&&>(args)...);
  }

  /// f(controller) with the controller's own type.
  template <class F>
  decltype(auto) visit(F&& f) {
    return std::visit(static_cast<F&&>(f), v_);
  }
  template <class F>
  decltype(auto) visit(F&& f) const {
    return std::visit(static_cast<F&&>(f), v_);
  }

 private:
  Variant v_{};
};

}  // namespace pregme
