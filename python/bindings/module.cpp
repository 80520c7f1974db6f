// modalbrake._core: the real-time C++ core, bound for Python (dynamic DoF count).
#include "bindings.hpp"

namespace nb = nanobind;

NB_MODULE(_core, m) {
  m.doc() = "Real-time core of modalbrake (C++17 + Eigen), dynamic DoF count.";
  m.attr("__version__") = MODALBRAKE_VERSION_INFO;
#ifdef NDEBUG
  // At interpreter exit nanobind reports as leaked every instance that Python objects
  // still hold (Python does not free everything at exit). A Debug build keeps the report
  // for refcount work.
  nb::set_leak_warnings(false);
#endif
  modalbrake::python::bind_result(m);
  modalbrake::python::bind_modal_limits(m);
  modalbrake::python::bind_planner(m);
  modalbrake::python::bind_stop_model(m);
  modalbrake::python::bind_direct(m);
  modalbrake::python::bind_critical(m);
  modalbrake::python::bind_robot_model(m);
  modalbrake::python::bind_path(m);
}
