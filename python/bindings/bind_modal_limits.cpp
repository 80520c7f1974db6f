// Joint limits, modal decomposition and modal limits (limits.hpp, modal.hpp, modal_limits.hpp).
#include <optional>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>

#include "bindings.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using VectorX = Vector<Dynamic>;
using MatrixX = Matrix<Dynamic>;
using Limits = JointLimits<Dynamic>;

namespace {

LimitsMethod parse_method(const std::string& name) {
  LimitsMethod method;
  if (!parse(name.c_str(), method))
    throw nb::value_error(("method must be 'conservative', 'optimized' or 'orthant', not '" + name + "'").c_str());
  return method;
}

VectorX or_zero(const std::optional<VectorX>& x, Index n) { return x ? *x : VectorX::Zero(n); }

}  // namespace

void bind_modal_limits(nb::module_& m) {
  nb::class_<Limits>(m, "JointLimits", "Joint limits of eq. (5) as the core holds them (validated).")
      .def(
          "__init__",
          [](Limits* self, const VectorX& q_min, const VectorX& q_max, const VectorX& dq_max,
             const VectorX& ddq_max, const VectorX& dddq_max, const VectorX& tau_min, const VectorX& tau_max,
             const VectorX& dtau_max) {
            Limits L(dq_max.size());
            L.q_min = q_min; L.q_max = q_max; L.dq_max = dq_max; L.ddq_max = ddq_max;
            L.dddq_max = dddq_max; L.tau_min = tau_min; L.tau_max = tau_max; L.dtau_max = dtau_max;
            raise_if_error(validate(L));
            new (self) Limits(std::move(L));
          },
          "q_min"_a, "q_max"_a, "dq_max"_a, "ddq_max"_a, "dddq_max"_a, "tau_min"_a, "tau_max"_a, "dtau_max"_a,
          "Validates and stores the limits; raises InvalidInputError naming field, joint, value and bound.")
      .def_prop_ro("dofs", &Limits::dofs)
      .def_ro("q_min", &Limits::q_min)
      .def_ro("q_max", &Limits::q_max)
      .def_ro("dq_max", &Limits::dq_max)
      .def_ro("ddq_max", &Limits::ddq_max)
      .def_ro("dddq_max", &Limits::dddq_max)
      .def_ro("tau_min", &Limits::tau_min)
      .def_ro("tau_max", &Limits::tau_max)
      .def_ro("dtau_max", &Limits::dtau_max);

  m.def(
      "modal_decomposition",
      [](const MatrixX& M) {
        ModalDecomposition<Dynamic> modal(M.rows());
        raise_if_error(modal.compute(M));
        return std::make_pair(modal.Q(), modal.m());
      },
      "M"_a,
      "M = Q diag(m) Q^T for a symmetric positive-definite mass matrix M [kg m^2].\n"
      "Returns (Q, m): orthogonal Q (columns the modal directions, largest entry of each\n"
      "positive) and modal masses m in ascending order.");

  nb::class_<ModalLimits<Dynamic>>(m, "CoreModalLimits", "Modal limits per modal coordinate.")
      .def_ro("dq_max", &ModalLimits<Dynamic>::dq_max, "modal velocity half-width [rad/s]")
      .def_ro("ddq_min", &ModalLimits<Dynamic>::ddq_min, "lower modal acceleration bound [rad/s^2]")
      .def_ro("ddq_max", &ModalLimits<Dynamic>::ddq_max, "upper modal acceleration bound [rad/s^2]")
      .def_ro("dddq_max", &ModalLimits<Dynamic>::dddq_max, "modal jerk half-width [rad/s^3]")
      .def_ro("tau_min", &ModalLimits<Dynamic>::tau_min, "lower modal torque bound [Nm]")
      .def_ro("tau_max", &ModalLimits<Dynamic>::tau_max, "upper modal torque bound [Nm]")
      .def_ro("iterations", &ModalLimits<Dynamic>::iterations, "interior-point iterations (0: closed form)");

  m.def(
      "modal_limits",
      [](const MatrixX& M, const Limits& limits, const std::string& method, const std::optional<MatrixX>& Mdot,
         const std::optional<VectorX>& dq, const std::optional<VectorX>& ddq, const std::optional<VectorX>& n) {
        const Index dofs = M.rows();
        const LimitsMethod parsed = parse_method(method);
        ModalDecomposition<Dynamic> modal(dofs);
        raise_if_error(check_size(limits.dq_max, dofs, Field::dq_max));
        raise_if_error(modal.compute(M));
        LimitsState<Dynamic> state(dofs);
        if (Mdot) state.Mdot = *Mdot;
        state.dq = or_zero(dq, dofs);
        state.ddq = or_zero(ddq, dofs);
        state.n = or_zero(n, dofs);
        ModalLimitsCalculator<Dynamic> calculator(dofs);
        ModalLimits<Dynamic> out(dofs);
        raise_if_error(calculator.compute(modal, limits, parsed, state, out));
        return out;
      },
      "M"_a, "limits"_a, "method"_a = "conservative", "Mdot"_a = nb::none(), "dq"_a = nb::none(),
      "ddq"_a = nb::none(), "n"_a = nb::none(),
      "Modal limits for mass matrix M and joint limits (see modalbrake.modal_limits).");
}

}  // namespace modalbrake::python
