#pragma once
// Shared pieces of the nanobind module: the exception that carries a core report to
// Python, and one registration function per header family.
#include <exception>
#include <string>

#include <nanobind/nanobind.h>

#include "modalbrake/result.hpp"

namespace modalbrake::python {

/// Thrown by the bindings when the core refuses an input; translated into the matching
/// exception of modalbrake.errors (with code, field, index, value, bound).
struct CoreError : std::exception {
  explicit CoreError(const InputError& e) : error(e), text(message(e)) {}
  const char* what() const noexcept override { return text.c_str(); }
  InputError error;
  std::string text;
};

inline void raise_if_error(const InputError& e) {
  if (!e.ok()) throw CoreError(e);
}

void bind_result(nanobind::module_& m);
void bind_modal_limits(nanobind::module_& m);

}  // namespace modalbrake::python
