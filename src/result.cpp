#include "modalbrake/result.hpp"

#include <cmath>
#include <cstdio>

namespace modalbrake {

const char* to_string(Result code) noexcept {
  switch (code) {
    case Result::Ok: return "Ok";
    case Result::ErrorNotFinite: return "ErrorNotFinite";
    case Result::ErrorWrongSize: return "ErrorWrongSize";
    case Result::ErrorNotSymmetric: return "ErrorNotSymmetric";
    case Result::ErrorNotPositiveDefinite: return "ErrorNotPositiveDefinite";
    case Result::ErrorNonPositiveLimit: return "ErrorNonPositiveLimit";
    case Result::ErrorInvertedBounds: return "ErrorInvertedBounds";
    case Result::ErrorTorqueBoundsExcludeZero: return "ErrorTorqueBoundsExcludeZero";
    case Result::ErrorOutOfRange: return "ErrorOutOfRange";
    case Result::ErrorInfeasibleLimits: return "ErrorInfeasibleLimits";
    case Result::ErrorNumerical: return "ErrorNumerical";
  }
  return "UnknownResult";
}

const char* to_string(Field field) noexcept {
  switch (field) {
    case Field::None: return "input";
    case Field::q: return "q";
    case Field::dq: return "dq";
    case Field::ddq: return "ddq";
    case Field::tau: return "tau";
    case Field::M: return "M";
    case Field::Mdot: return "Mdot";
    case Field::n: return "n";
    case Field::q_min: return "q_min";
    case Field::q_max: return "q_max";
    case Field::dq_max: return "dq_max";
    case Field::ddq_max: return "ddq_max";
    case Field::dddq_max: return "dddq_max";
    case Field::tau_min: return "tau_min";
    case Field::tau_max: return "tau_max";
    case Field::dtau_max: return "dtau_max";
    case Field::dtau_reserve: return "dtau_reserve";
    case Field::dtau_shift: return "dtau_shift";
    case Field::dn_dv: return "dn_dv";
    case Field::instants: return "instants";
    case Field::t: return "t";
    case Field::path_s: return "path_s";
    case Field::path_q: return "path_q";
    case Field::path_dq_ds: return "path_dq_ds";
    case Field::path_ddq_ds2: return "path_ddq_ds2";
    case Field::s: return "s";
    case Field::ds: return "ds";
    case Field::dds: return "dds";
  }
  return "unknown";
}

const char* unit(Field field) noexcept {
  switch (field) {
    case Field::q: case Field::q_min: case Field::q_max: case Field::path_q: return "rad";
    case Field::path_s: case Field::s: return "path unit";
    case Field::path_dq_ds: return "rad/path unit";
    case Field::path_ddq_ds2: return "rad/path unit^2";
    case Field::ds: return "path unit/s";
    case Field::dds: return "path unit/s^2";
    case Field::dq: case Field::dq_max: return "rad/s";
    case Field::ddq: case Field::ddq_max: return "rad/s^2";
    case Field::dddq_max: return "rad/s^3";
    case Field::tau: case Field::n: case Field::tau_min: case Field::tau_max: return "Nm";
    case Field::dtau_max: case Field::dtau_reserve: case Field::dtau_shift: return "Nm/s";
    case Field::M: return "kg m^2";
    case Field::Mdot: return "kg m^2/s";
    case Field::dn_dv: return "Nm s/rad";
    case Field::t: return "s";
    case Field::instants: return "";
    case Field::None: return "";
  }
  return "";
}

int format_message(const InputError& e, char* buffer, std::size_t size) noexcept {
  if (buffer == nullptr || size == 0) return 0;
  char name[48];  // the field, inside its StopModel instant where it is one's
  if (e.instant >= 0)
    std::snprintf(name, sizeof(name), "instants[%d].%s", e.instant, to_string(e.field));
  else
    std::snprintf(name, sizeof(name), "%s", to_string(e.field));
  const char* f = name;
  const char* u = unit(e.field);
  char where[96];
  if (e.index >= 0 && e.column >= 0) {
    std::snprintf(where, sizeof(where), "%s[%d,%d]", f, e.index, e.column);
  } else if (e.index >= 0) {
    std::snprintf(where, sizeof(where), "%s[%d]", f, e.index);
  } else {
    std::snprintf(where, sizeof(where), "%s", f);
  }
  switch (e.code) {
    case Result::Ok:
      return std::snprintf(buffer, size, "ok");
    case Result::ErrorNotFinite:
      return std::snprintf(buffer, size, "%s = %g must be finite [%s]", where, e.value, u);
    case Result::ErrorWrongSize:
      return std::snprintf(buffer, size, "%s has size %d, expected %d", f,
                           static_cast<int>(e.value), static_cast<int>(e.bound));
    case Result::ErrorNotSymmetric:
      return std::snprintf(buffer, size,
                           "%s is not symmetric: %s - %s[%d,%d] = %g exceeds the tolerance %g [%s]",
                           f, where, f, e.column, e.index, e.value, e.bound, u);
    case Result::ErrorNotPositiveDefinite:
      return std::snprintf(buffer, size,
                           "%s is not positive definite: eigenvalue m[%d] = %g must be > %g [%s]",
                           f, e.index, e.value, e.bound, u);
    case Result::ErrorNonPositiveLimit:
      return std::snprintf(buffer, size, "%s = %g must be > %g [%s]", where, e.value, e.bound, u);
    case Result::ErrorInvertedBounds:
      return std::snprintf(buffer, size, "%s = %g must be below its upper bound %g [%s]", where,
                           e.value, e.bound, u);
    case Result::ErrorTorqueBoundsExcludeZero:
      return std::snprintf(buffer, size,
                           "torque bound %s (less the nonlinear torque n, where given) = %g must be "
                           "%s 0, else no braking torque is left [%s]",
                           where, e.value, e.field == Field::tau_min ? "<" : ">", u);
    case Result::ErrorOutOfRange:  // above the largest magnitude, or a limit below the smallest
      return std::snprintf(buffer, size, "%s = %g is out of range: its magnitude must be %s %g [%s]", where,
                           e.value, std::abs(e.value) > e.bound ? "<=" : ">=", e.bound, u);
    case Result::ErrorInfeasibleLimits:
      if (e.field == Field::dtau_reserve)  // a joint-space stop's model (StopModel)
        return std::snprintf(buffer, size,
                             "no torque rate left: %s (the largest of the trigger's and the instants', with "
                             "the largest |dtau_shift|, the rate of n) leaves %g of dtau_max, must leave > 0 [%s]",
                             where, e.value, u);
      return std::snprintf(buffer, size,
                           "no admissible modal box: %s has %g left after the current motion "
                           "(Mdot ddq, or the current acceleration), must be > 0 [%s]",
                           where, e.value, u);
    case Result::ErrorNumerical:
      return std::snprintf(buffer, size,
                           "numerical failure planning from %s (entry %g, needs a finite "
                           "value >= %g): limits too extreme relative to each other",
                           where, e.value, e.bound);
  }
  return std::snprintf(buffer, size, "unknown result code %d", static_cast<int>(e.code));
}

std::string message(const InputError& error) {
  char buffer[256];
  format_message(error, buffer, sizeof(buffer));
  return std::string(buffer);
}

}  // namespace modalbrake
