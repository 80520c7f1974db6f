// Joint limits, modal decomposition and modal limits (limits.hpp, modal.hpp, modal_limits.hpp).
#include <optional>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include "bindings.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Limits = JointLimits<Dynamic>;

namespace {

LimitsMethod parse_method(const std::string& name) {
  LimitsMethod method;
  if (!parse(name.c_str(), method))
    throw nb::value_error(("method must be 'conservative', 'optimized' or 'orthant', not '" + name + "'").c_str());
  return method;
}

}  // namespace

void bind_modal_limits(nb::module_& m) {
  nb::class_<Limits>(m, "JointLimits", "Joint limits of eq. (5) as the core holds them (validated).")
      .def(
          "__init__",
          [](Limits* self, const Eigen::VectorXd& q_min, const Eigen::VectorXd& q_max, const Eigen::VectorXd& dq_max,
             const Eigen::VectorXd& ddq_max, const Eigen::VectorXd& dddq_max, const Eigen::VectorXd& tau_min,
             const Eigen::VectorXd& tau_max, const Eigen::VectorXd& dtau_max, int torque_interface) {
            const Index n = dq_max.size();
            Limits L(checked_dofs<Dynamic>(n));
            L.q_min = to_core(q_min, n, Field::q_min); L.q_max = to_core(q_max, n, Field::q_max);
            L.dq_max = to_core(dq_max, n, Field::dq_max); L.ddq_max = to_core(ddq_max, n, Field::ddq_max);
            L.dddq_max = to_core(dddq_max, n, Field::dddq_max); L.tau_min = to_core(tau_min, n, Field::tau_min);
            L.tau_max = to_core(tau_max, n, Field::tau_max); L.dtau_max = to_core(dtau_max, n, Field::dtau_max);
            L.torque_interface = torque_interface_from(torque_interface);
            raise_if_error(validate(L));
            new (self) Limits(std::move(L));
          },
          "q_min"_a, "q_max"_a, "dq_max"_a, "ddq_max"_a, "dddq_max"_a, "tau_min"_a, "tau_max"_a, "dtau_max"_a,
          "torque_interface"_a = 0,
          "Validates and stores the limits; raises InvalidInputError naming field, joint, value and bound.")
      .def_prop_ro("dofs", &Limits::dofs)
      .def_ro("q_min", &Limits::q_min)
      .def_ro("q_max", &Limits::q_max)
      .def_ro("dq_max", &Limits::dq_max)
      .def_ro("ddq_max", &Limits::ddq_max)
      .def_ro("dddq_max", &Limits::dddq_max)
      .def_ro("tau_min", &Limits::tau_min)
      .def_ro("tau_max", &Limits::tau_max)
      .def_ro("dtau_max", &Limits::dtau_max)
      .def_prop_ro("torque_interface", [](const Limits& L) { return int(L.torque_interface); },
                   "0: actuator, 1: without gravity, 2: compensated (torque_interface.hpp)");

  m.def(
      "modal_decomposition",
      [](const Eigen::MatrixXd& M) {
        ModalDecomposition<Dynamic> modal(M.rows());
        raise_if_error(modal.compute(to_core(M, M.rows(), Field::M)));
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
      .def_ro("iterations", &ModalLimits<Dynamic>::iterations, "interior-point iterations (0: closed form)")
      .def_ro("converged", &ModalLimits<Dynamic>::converged,
              "every interior-point solve ended on its certified gap (else a box may be below the optimum)");

  m.def(
      "modal_limits",
      [](const Eigen::MatrixXd& M, const Limits& limits, const std::string& method,
         const std::optional<Eigen::MatrixXd>& Mdot, const std::optional<Eigen::VectorXd>& dq,
         const std::optional<Eigen::VectorXd>& ddq, const std::optional<Eigen::VectorXd>& n) {
        const Index dofs = M.rows();
        const LimitsMethod parsed = parse_method(method);
        ModalDecomposition<Dynamic> modal(dofs);
        raise_if_error(check_size(limits.dq_max, dofs, Field::dq_max));
        raise_if_error(modal.compute(to_core(M, dofs, Field::M)));
        LimitsState<Dynamic> state(dofs);
        if (Mdot) state.Mdot = to_core(*Mdot, dofs, Field::Mdot);
        if (dq) state.dq = to_core(*dq, dofs, Field::dq);
        if (ddq) state.ddq = to_core(*ddq, dofs, Field::ddq);
        if (n) state.n = to_core(*n, dofs, Field::n);
        ModalLimitsCalculator<Dynamic> calculator(dofs);
        ModalLimits<Dynamic> out(dofs);
        raise_if_error(calculator.compute(modal, limits, parsed, state, out));
        return std::make_tuple(out, modal.Q(), modal.m());
      },
      "M"_a, "limits"_a, "method"_a = "conservative", "Mdot"_a = nb::none(), "dq"_a = nb::none(),
      "ddq"_a = nb::none(), "n"_a = nb::none(),
      "(limits, Q, m) for mass matrix M and joint limits (see modalbrake.modal_limits).");

  m.def(
      "fit_modal_limits",
      [](const Eigen::MatrixXd& M, const Limits& limits, const Eigen::VectorXd& dq_max, const Eigen::VectorXd& ddq_max,
         const Eigen::VectorXd& dddq_max, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n) {
        const Index dofs = M.rows();
        ModalDecomposition<Dynamic> modal(dofs);
        raise_if_error(check_size(limits.dq_max, dofs, Field::dq_max));
        raise_if_error(modal.compute(to_core(M, dofs, Field::M)));
        LimitsState<Dynamic> state(dofs);
        state.Mdot = to_core(Mdot, dofs, Field::Mdot);
        state.n = to_core(n, dofs, Field::n);
        ModalLimits<Dynamic> given(dofs), out(dofs);
        given.dq_max = to_core(dq_max, dofs, Field::dq_max);
        given.ddq_max = to_core(ddq_max, dofs, Field::ddq_max);
        given.dddq_max = to_core(dddq_max, dofs, Field::dddq_max);
        ModalLimitsCalculator<Dynamic> calculator(dofs);
        double scale[3];
        raise_if_error(calculator.fit(modal, limits, state, given, out, scale));
        return std::make_tuple(out.dq_max, out.ddq_max, out.dddq_max, std::make_tuple(scale[0], scale[1], scale[2]));
      },
      "M"_a, "limits"_a, "dq_max"_a, "ddq_max"_a, "dddq_max"_a, "Mdot"_a, "n"_a,
      "(dq_max, ddq_max, dddq_max, (k_v, k_a, k_j)): the symmetric modal boxes given, each scaled by the largest "
      "k <= 1 with which it holds at M, Mdot, n (ModalLimitsCalculator::fit).");
}

}  // namespace modalbrake::python
