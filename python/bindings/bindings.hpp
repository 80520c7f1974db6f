#pragma once
// Shared pieces of the nanobind module: the exception that carries a core report to
// Python, and one registration function per header family.
#include <exception>
#include <string>

#include <nanobind/nanobind.h>

#include "modalbrake/input_check.hpp"
#include "modalbrake/result.hpp"
#include "modalbrake/types.hpp"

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

/// NumPy arrives as unbounded Eigen types; the core's dynamic types hold at most
/// kMaxDynamicDofs entries. Sizes are checked (and reported) before the copy.
inline Vector<Eigen::Dynamic> to_core(const Eigen::VectorXd& x, Index n, Field field) {
  raise_if_error(check_size(x, checked_dofs<Eigen::Dynamic>(n), field));
  return Vector<Eigen::Dynamic>(x);
}
inline Matrix<Eigen::Dynamic> to_core(const Eigen::MatrixXd& A, Index n, Field field) {
  raise_if_error(check_square(A, checked_dofs<Eigen::Dynamic>(n), field));
  return Matrix<Eigen::Dynamic>(A);
}

void bind_result(nanobind::module_& m);
void bind_modal_limits(nanobind::module_& m);
void bind_planner(nanobind::module_& m);
void bind_direct(nanobind::module_& m);
void bind_critical(nanobind::module_& m);
void bind_robot_model(nanobind::module_& m);

}  // namespace modalbrake::python
