// Result codes, and the translation of a core report into a Python exception.
#include <nanobind/stl/string.h>

#include "bindings.hpp"

namespace nb = nanobind;

namespace modalbrake::python {

void bind_result(nb::module_& m) {
  nb::enum_<Result>(m, "Result", "Status codes of the real-time core (stable values).")
      .value("Ok", Result::Ok)
      .value("ErrorNotFinite", Result::ErrorNotFinite)
      .value("ErrorWrongSize", Result::ErrorWrongSize)
      .value("ErrorNotSymmetric", Result::ErrorNotSymmetric)
      .value("ErrorNotPositiveDefinite", Result::ErrorNotPositiveDefinite)
      .value("ErrorNonPositiveLimit", Result::ErrorNonPositiveLimit)
      .value("ErrorInvertedBounds", Result::ErrorInvertedBounds)
      .value("ErrorTorqueBoundsExcludeZero", Result::ErrorTorqueBoundsExcludeZero)
      .value("ErrorOutOfRange", Result::ErrorOutOfRange)
      .value("ErrorInfeasibleLimits", Result::ErrorInfeasibleLimits)
      .value("ErrorNumerical", Result::ErrorNumerical);

  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const CoreError& err) {
      const InputError& e = err.error;
      nb::object errors = nb::module_::import_("modalbrake.errors");
      nb::object exc = errors.attr("from_core")(static_cast<int>(e.code), to_string(e.field), e.index,
                                                e.column, e.value, e.bound, err.text, e.instant);
      PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(exc.ptr())), exc.ptr());
    }
  });
}

}  // namespace modalbrake::python
