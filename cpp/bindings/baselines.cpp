#include <nanobind/nanobind.h>

namespace nb = nanobind;

void bind_baselines(nb::module_& m) { (void)m; }
