#pragma once
/// Result codes and the input report of the real-time core.
///
/// Every real-time entry point returns an `InputError` (code plus the offending field,
/// index, value and bound) instead of throwing. The report is a plain struct: filling
/// it allocates nothing, so the caller learns *why* an input was refused even inside
/// the control loop. `format_message()` writes a human-readable sentence into a caller
/// buffer (also allocation-free); Python raises an exception with that sentence.
#include <cstddef>
#include <string>

namespace modalbrake {

/// Stable status codes. Negative values are errors; nothing is computed.
enum class Result : int {
  Ok = 0,
  ErrorNotFinite = -100,                ///< a NaN or infinite entry
  ErrorWrongSize = -101,                ///< a vector or matrix of the wrong size
  ErrorNotSymmetric = -102,             ///< mass matrix not symmetric (to tolerance)
  ErrorNotPositiveDefinite = -103,      ///< mass matrix not positive definite
  ErrorNonPositiveLimit = -104,         ///< a limit that must be > 0 is not
  ErrorInvertedBounds = -105,           ///< a lower bound not below its upper bound
  ErrorTorqueBoundsExcludeZero = -106,  ///< compensated torque box [tau_min-n, tau_max-n] excludes 0
  ErrorOutOfRange = -107,               ///< finite, but beyond the range the core plans in (input_check.hpp)
  ErrorInfeasibleLimits = -110,         ///< no admissible modal box (field dtau_reserve: no torque rate left)
  ErrorNumerical = -120,                ///< a decomposition or solver failed numerically
};

/// The input a report refers to. Names are the paper's symbols.
enum class Field : int {
  None = 0,
  q, dq, ddq, tau, M, Mdot, n,
  q_min, q_max, dq_max, ddq_max, dddq_max, tau_min, tau_max, dtau_max,
  dtau_reserve,  ///< torque rate kept for the rate of n (StopModel, ModelInstant)
  dtau_shift,    ///< the rate of n, signed (StopModel, ModelInstant)
  dn_dv,         ///< how the rate of n grows with the acceleration (StopModel, ModelInstant)
  instants,      ///< the instants of a StopModel (their count)
  t,             ///< when along the stop a ModelInstant holds
  path_s,        ///< the path parameter of a path sample (JointPath)
  path_q,        ///< q(s) at a path sample
  path_dq_ds,    ///< dq/ds at a path sample
  path_ddq_ds2,  ///< d^2q/ds^2 at a path sample
  s,             ///< the path parameter at the trigger (PathState)
  ds,            ///< ds/dt at the trigger
  dds,           ///< d^2s/dt^2 at the trigger
};

/// What went wrong, without allocating. `index` is the joint (or matrix row), `column`
/// the matrix column (-1 for vectors), `instant` the StopModel instant the field is of
/// (-1: none); `value` the offending number and `bound` the bound it broke (for a size
/// error: the size found and the size expected).
struct InputError {
  Result code{Result::Ok};
  Field field{Field::None};
  int index{-1};
  int column{-1};
  int instant{-1};
  double value{0.0};
  double bound{0.0};

  [[nodiscard]] constexpr bool ok() const noexcept { return code == Result::Ok; }
  [[nodiscard]] constexpr explicit operator bool() const noexcept { return ok(); }
};

[[nodiscard]] constexpr InputError make_error(Result code, Field field, int index, int column,
                                              double value, double bound) noexcept {
  return InputError{code, field, index, column, -1, value, bound};
}

/// Name of a result code, e.g. "ErrorNotFinite".
const char* to_string(Result code) noexcept;
/// Name of a field, e.g. "ddq_max".
const char* to_string(Field field) noexcept;
/// SI unit of a field, e.g. "rad/s^2".
const char* unit(Field field) noexcept;

/// Writes a sentence such as "ddq_max[3] = -2 must be > 0 [rad/s^2]" into `buffer`
/// (always NUL-terminated). Real-time safe. Returns the snprintf length.
int format_message(const InputError& error, char* buffer, std::size_t size) noexcept;
/// Same sentence as a std::string (allocates; not for the control loop).
std::string message(const InputError& error);

}  // namespace modalbrake
