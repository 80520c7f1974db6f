// The direct stop and its planner (direct_stop.hpp).
#include <nanobind/eigen/dense.h>

#include "bind_sampling.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Planner = DirectPlanner<Dynamic>;
using Plan = DirectPlan<Dynamic>;

void bind_direct(nb::module_& m) {
  auto plan = nb::class_<Plan>(m, "CoreDirectPlan",
                               "A planned direct stop: one joint-space acceleration trapezoid, or two groups of "
                               "joints when a position limit split it.")
                  .def_ro("groups", &Plan::groups, "1, or 2 after a position-limit split")
                  .def_ro("share", &Plan::share, "group 0's share of the torque and torque-rate limits")
                  .def_prop_ro("r1", [](const Plan& p) { return p.group[0].r1; }, "first ramp of group 0 [s]")
                  .def_prop_ro("h", [](const Plan& p) { return p.group[0].h; }, "plateau of group 0 [s]")
                  .def_prop_ro("r2", [](const Plan& p) { return p.group[0].r2; }, "last ramp of group 0 [s]")
                  .def_prop_ro("split_ramps",
                               [](const Plan& p) {
                                 const auto& g = p.group[1];
                                 return std::vector<double>{g.r1, g.h, g.r2};
                               },
                               "r1, h, r2 of group 1 (the joints that crossed a position limit; zeros unless split) [s]")
                  .def_prop_ro("ddq_p",
                               [](const Plan& p) {
                                 Eigen::VectorXd a = p.group[0].ddq_p;
                                 if (p.groups > 1) a += p.group[1].ddq_p;
                                 return a;
                               },
                               "plateau acceleration of every joint (each in its group) [rad/s^2]")
                  .def_prop_ro("method", [](const Plan&) { return std::string("direct"); });
  def_stop_protocol<Plan>(plan);

  def_joint_space_planner<Planner, Plan>(m, "CoreDirectPlanner", "Plans direct stops (real-time core).", "direct");
}

}  // namespace modalbrake::python
