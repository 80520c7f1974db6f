// The critical-joint stop and its planner (critical_stop.hpp, knot_plan.hpp).
#include <nanobind/eigen/dense.h>
#include <optional>
#include <vector>

#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "bind_sampling.hpp"
#include "modalbrake/critical_stop.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Planner = CriticalPlanner<Dynamic>;
using Plan = KnotPlan<Dynamic>;

void bind_critical(nb::module_& m) {
  auto plan = nb::class_<Plan>(m, "CoreKnotPlan",
                               "A planned stop with piecewise-linear joint acceleration: the critical-joint "
                               "stop, or the direct stop it fell back to.")
                  .def_ro("critical", &Plan::critical, "True: the critical-joint structure; False: the direct stop")
                  .def_ro("critical_joint", &Plan::critical_joint, "joint held at its acceleration limit (-1: none)")
                  .def_prop_ro("knot_times",
                               [](const Plan& p) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.t, p.knots)); },
                               "knot times [s]")
                  .def_prop_ro("knot_accelerations",
                               [](const Plan& p) {
                                 Samples a(p.knots, p.dofs());
                                 for (int k = 0; k < p.knots; ++k) a.row(k) = p.ddq[k].transpose();
                                 return a;
                               },
                               "joint acceleration at each knot [rad/s^2], shape (knots, dofs)")
                  .def_prop_ro("method", [](const Plan&) { return std::string("critical"); });
  def_stop_protocol<Plan>(plan);

  nb::class_<Planner>(m, "CoreCriticalPlanner", "Plans critical-joint stops (real-time core).")
      .def(nb::init<const JointLimits<Dynamic>&>(), "limits"_a)
      .def_prop_ro("method", [](const Planner&) { return std::string("critical"); })
      .def(
          "plan",
          [](Planner& planner, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq,
             const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n,
             const std::vector<Eigen::MatrixXd>& M_path, const std::optional<Eigen::VectorXd>& dtau_reserve,
             const std::optional<Eigen::VectorXd>& M_path_times, const std::vector<Eigen::VectorXd>& dtau_reserve_path) {
            const Index dofs = planner.limits().dofs();
            const BrakeInput<Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
            const DirectModel<Dynamic> model = make_model(dofs, M_path, dtau_reserve, M_path_times, dtau_reserve_path);
            Plan plan(dofs);
            raise_if_error(planner.plan(in, model, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "M_path"_a = std::vector<Eigen::MatrixXd>(),
          "dtau_reserve"_a = nb::none(), "M_path_times"_a = nb::none(),
          "dtau_reserve_path"_a = std::vector<Eigen::VectorXd>(),
          "Plans the stop from the state at the trigger; M_path (up to 4 mass matrices along the stop), "
          "dtau_reserve [Nm/s], M_path_times [s] (when along the stop each M_path matrix holds) and "
          "dtau_reserve_path [Nm/s] (the torque rate to keep free at each of those instants) as in DirectModel.");
}

}  // namespace modalbrake::python
