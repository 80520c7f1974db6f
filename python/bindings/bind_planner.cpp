// The braking planner and its plan (planner.hpp).
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include "bind_sampling.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using VectorX = Vector<Dynamic>;
using MatrixX = Matrix<Dynamic>;
using Planner = SharedPlanner<ModalPlanner<Dynamic>>;
using Plan = BrakePlan<Dynamic>;

void bind_planner(nb::module_& m) {
  auto plan = nb::class_<Plan>(m, "CoreBrakePlan", "A planned synchronised modal stop (M frozen at the trigger).")
      .def_ro("Q", &Plan::Q, "modal directions at the trigger")
      .def_ro("m", &Plan::m, "modal masses [kg m^2]")
      .def_ro("dq_Q0", &Plan::dq_Q0, "modal velocity at the trigger [rad/s]")
      .def_ro("ddq_Q0", &Plan::ddq_Q0, "modal acceleration at the trigger [rad/s^2]")
      .def_prop_ro("method", [](const Plan& p) { return std::string(to_string(p.method)); },
                   "modal limits actually used")
      .def_prop_ro("braking_slopes", [](const Plan& p) {
            VectorX a(p.dofs());
            for (Index i = 0; i < p.dofs(); ++i) a[i] = p.profiles[size_t(i)].a_b;
            return a;
          }, "modal braking slope a_b per coordinate [rad/s^2]");
  def_stop_protocol<Plan>(plan);

  nb::class_<Planner>(m, "CoreModalPlanner", "Plans synchronised modal stops (real-time core).")
      .def(
          "__init__",
          [](Planner* self, const JointLimits<Dynamic>& limits, const std::string& method) {
            LimitsMethod parsed;
            if (!parse(method.c_str(), parsed))
              throw nb::value_error(("method must be 'conservative', 'optimized' or 'orthant', not '" + method + "'").c_str());
            new (self) Planner(limits, parsed);
          },
          "limits"_a, "method"_a = "conservative")
      .def_prop_ro("method", [](const Planner& p) { return std::string(to_string(p.planner().method())); })
      .def(
          "plan",
          [](Planner& planner, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq,
             const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n) {
            const Index dofs = planner.planner().limits().dofs();
            const BrakeInput<Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
            Plan plan(dofs);
            raise_if_error(planner.plan(in, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "Plans the stop from the state at the trigger (without the GIL).");
}

}  // namespace modalbrake::python
