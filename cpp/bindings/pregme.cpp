#include <nanobind/nanobind.h>

namespace nb = nanobind;

void bind_pregme(nb::module_& m) { (void)m; }
