// The direct stop and its planner (direct_stop.hpp).
#include <nanobind/eigen/dense.h>
#include <optional>
#include <vector>

#include <nanobind/stl/optional.h>
#include <nanobind/stl/vector.h>
#include <nanobind/stl/string.h>

#include "bind_sampling.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Planner = DirectPlanner<Dynamic>;
using Plan = DirectPlan<Dynamic>;

void bind_direct(nb::module_& m) {
  auto plan = nb::class_<Plan>(m, "CoreDirectPlan", "A planned direct stop: one joint-space acceleration trapezoid.")
                  .def_ro("duration", &Plan::duration, "trigger to rest [s]")
                  .def_ro("flags", &Plan::flags, "PlanFlag bits")
                  .def_ro("q0", &Plan::q0, "position at the trigger [rad]")
                  .def_ro("q_stop", &Plan::q_stop, "predicted rest position [rad]")
                  .def_ro("M", &Plan::M, "mass matrix at the trigger [kg m^2]")
                  .def_ro("r1", &Plan::r1, "first ramp [s]")
                  .def_ro("h", &Plan::h, "plateau [s]")
                  .def_ro("r2", &Plan::r2, "last ramp [s]")
                  .def_ro("ddq_p", &Plan::ddq_p, "plateau acceleration [rad/s^2]")
                  .def_prop_ro("method", [](const Plan&) { return std::string("direct"); });
  def_sampling<Plan>(plan);

  nb::class_<Planner>(m, "CoreDirectPlanner", "Plans direct stops (real-time core).")
      .def(nb::init<const JointLimits<Dynamic>&>(), "limits"_a)
      .def_prop_ro("method", [](const Planner&) { return std::string("direct"); })
      .def(
          "plan",
          [](Planner& planner, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq,
             const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n,
             const std::vector<Eigen::MatrixXd>& M_path, const std::optional<Eigen::VectorXd>& dtau_reserve) {
            const Index dofs = planner.limits().dofs();
            const BrakeInput<Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
            DirectModel<Dynamic> model(dofs);
            if (M_path.size() > size_t(DirectModel<Dynamic>::kMaxMassMatrices))
              raise_if_error(make_error(Result::ErrorWrongSize, Field::M_path, -1, -1, double(M_path.size()),
                                        DirectModel<Dynamic>::kMaxMassMatrices));
            for (const auto& Mk : M_path) model.M[model.mass_matrices++] = to_core(Mk, dofs, Field::M_path);
            if (dtau_reserve) model.dtau_reserve = to_core(*dtau_reserve, dofs, Field::dtau_reserve);
            Plan plan(dofs);
            raise_if_error(planner.plan(in, model, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "M_path"_a = std::vector<Eigen::MatrixXd>(),
          "dtau_reserve"_a = nb::none(),
          "Plans the stop from the state at the trigger; M_path (up to 4 mass matrices along the stop) and "
          "dtau_reserve [Nm/s] as in DirectModel.");
}

}  // namespace modalbrake::python
