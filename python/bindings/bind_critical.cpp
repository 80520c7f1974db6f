// The critical-joint stop and its planner (critical_stop.hpp, knot_plan.hpp).
#include <nanobind/eigen/dense.h>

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

  using Shared = SharedPlanner<Planner>;
  const CriticalBudget defaults;
  m.attr("CRITICAL_BUDGET") = nb::make_tuple(defaults.lp_solves, defaults.pivots);
  def_joint_space_planner<Planner, Plan>(m, "CoreCriticalPlanner", "Plans critical-joint stops (real-time core).",
                                         "critical")
      .def(
          "__init__",
          [](Shared* self, const JointLimits<Dynamic>& limits, int lp_solves, int pivots) {
            new (self) Shared(limits, CriticalBudget{lp_solves, pivots});
          },
          "limits"_a, "lp_solves"_a = defaults.lp_solves, "pivots"_a = defaults.pivots,
          "With the work budget of each plan: LP solves and simplex pivots (critical_budget.hpp).")
      .def_prop_ro("last_lp_solves", [](const Shared& p) { return p.planner().last_lp_solves(); },
                   "LP solves the last plan spent")
      .def_prop_ro("last_pivots", [](const Shared& p) { return p.planner().last_pivots(); },
                   "simplex pivots the last plan spent");
}

}  // namespace modalbrake::python
