#pragma once
// Shared pieces of the nanobind module: the exception that carries a core report to
// Python, and one registration function per header family.
#include <exception>
#include <mutex>
#include <string>
#include <utility>

#include <nanobind/nanobind.h>

#include "modalbrake/input_check.hpp"
#include "modalbrake/result.hpp"
#include "modalbrake/torque_interface.hpp"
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

/// The torque interface from its code in Python (limits.py's TORQUE_INTERFACES order).
inline TorqueInterface torque_interface_from(int code) {
  if (code < 0 || code > int(TorqueInterface::Compensated))
    throw nanobind::value_error("torque_interface must be 0 (actuator), 1 (without gravity) or 2 (compensated)");
  return TorqueInterface(code);
}

/// A planner as Python holds it: a planner is a workspace, so each runs one plan at a
/// time, and plan() runs without the GIL (its inputs already copied into core types), so
/// planners held by different Python threads plan in parallel.
template <class Planner>
class SharedPlanner {
 public:
  template <class... Args>
  explicit SharedPlanner(Args&&... args) : planner_(std::forward<Args>(args)...) {}
  SharedPlanner(const SharedPlanner&) = delete;  // (also keeps the constructor above from copying)
  SharedPlanner(SharedPlanner&&) = delete;

  [[nodiscard]] const Planner& planner() const noexcept { return planner_; }  ///< its limits, method

  /// use(planner) without the GIL, one thread at a time (e.g. a model pass planning with it).
  template <class Use>
  [[nodiscard]] InputError with_planner(Use&& use) {
    nanobind::gil_scoped_release release;  // first, so that a thread waiting below holds no GIL
    std::lock_guard<std::mutex> lock(mutex_);
    return use(planner_);
  }

  /// planner.plan(args..., out) without the GIL, one thread at a time.
  template <class... Args>
  [[nodiscard]] InputError plan(Args&&... args) {
    return with_planner([&](Planner& p) { return p.plan(std::forward<Args>(args)...); });
  }

 private:
  Planner planner_;
  std::mutex mutex_;
};

void bind_result(nanobind::module_& m);
void bind_modal_limits(nanobind::module_& m);
void bind_planner(nanobind::module_& m);
void bind_direct(nanobind::module_& m);
void bind_critical(nanobind::module_& m);
void bind_robot_model(nanobind::module_& m);
void bind_path(nanobind::module_& m);
void bind_stop_model(nanobind::module_& m);

}  // namespace modalbrake::python
