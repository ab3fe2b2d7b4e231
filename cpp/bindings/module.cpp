// pregme._core: nanobind glue only. Each binding file defines one bind_* function.
#include <nanobind/nanobind.h>

namespace nb = nanobind;

void bind_pregme(nb::module_& m);     // cpp/bindings/pregme.cpp: the PreGME core
void bind_baselines(nb::module_& m);  // cpp/bindings/baselines.cpp: PX4 cascade, INDI
void bind_flight(nb::module_& m);     // cpp/bindings/flight.cpp: pregme-flight (public flight code)

NB_MODULE(_core, m) {
  m.doc() = "PreGME controller core (C++17, Eigen) and the C++ baselines";
  bind_pregme(m);
  bind_baselines(m);
  bind_flight(m);
}
