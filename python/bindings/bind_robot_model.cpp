// The robot model on Pinocchio (pinocchio_model.hpp) and the model pass (model_pass.hpp).
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/unique_ptr.h>
#include <nanobind/stl/vector.h>

#include "bind_sampling.hpp"
#include "modalbrake/instantiations.hpp"
#include "modalbrake/model_pass.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Model = pinocchio::PinocchioModel;
using Pass = ModelPass<Dynamic>;

namespace {

Vector<Dynamic> state_vector(const Model& model, const Eigen::VectorXd& x, Field field) {
  return to_core(x, model.dofs(), field);
}

/// plan() of the model pass for one planner kind, the trigger state as the planners take it.
template <class Planner, class Plan>
void def_pass_plan(nb::class_<Pass>& cls) {
  cls.def(
      "plan",
      [](Pass& pass, SharedPlanner<Planner>& shared, const Eigen::VectorXd& q, const Eigen::VectorXd& dq,
         const Eigen::VectorXd& ddq, const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot,
         const Eigen::VectorXd& n, Model& model) {
        const Index dofs = shared.planner().limits().dofs();
        const BrakeInput<Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
        Plan plan(dofs);
        // Without the GIL: the caller (Robot.plan) holds its own lock on the pass and the model.
        raise_if_error(shared.with_planner([&](Planner& planner) { return pass.plan(planner, in, model, plan); }));
        return plan;
      },
      "planner"_a, "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "model"_a,
      "The stop from the state at the trigger with the robot model along it (model_pass.hpp).");
}

}  // namespace

void bind_robot_model(nb::module_& m) {
  m.attr("RATE_MARGIN") = kRateMargin;
  m.attr("INSTANT_TOLERANCE") = kInstantTolerance;
  m.attr("REST_TOLERANCE") = kRestPositionTolerance;
  nb::class_<Model>(m, "CorePinocchioModel",
                    "A URDF reduced to its moving joints on Pinocchio, in the C++ core (pinocchio_model.hpp).")
      .def_static(
          "from_urdf_xml",
          [](const std::string& xml, std::vector<int> moving_joints, std::vector<double> locked_configuration,
             const std::string& ee_frame, std::optional<double> payload_mass, const Eigen::Vector3d& payload_com,
             const Eigen::Matrix3d& payload_inertia) {
            pinocchio::ModelSpec spec;
            spec.moving_joints = std::move(moving_joints);
            spec.locked_configuration = std::move(locked_configuration);
            spec.ee_frame = ee_frame;
            spec.has_payload = payload_mass.has_value();
            if (payload_mass) spec.payload = pinocchio::Payload{*payload_mass, payload_com, payload_inertia};
            pinocchio::LoadResult loaded = Model::from_urdf_xml(xml, spec);
            if (!loaded) throw std::invalid_argument(loaded.error);
            return std::move(loaded.model);
          },
          "xml"_a, "moving_joints"_a, "locked_configuration"_a, "ee_frame"_a, "payload_mass"_a = nb::none(),
          "payload_com"_a = Eigen::Vector3d::Zero(), "payload_inertia"_a = Eigen::Matrix3d::Zero(),
          "Loads the URDF text; raises ValueError with a one-line reason.")
      .def_prop_ro("dofs", &Model::dofs)
      .def_prop_ro("joint_names", &Model::joint_names)
      .def_prop_ro("moving_joints", &Model::moving_joints)
      .def_prop_ro("ee_frame", &Model::ee_frame)
      .def_prop_ro("locked_configuration", [](const Model& model) { return model.locked_configuration(); })
      .def(
          "dynamics",
          [](Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, int torque_interface) {
            ModelState<Dynamic> at(model.dofs());
            at.rated_torque = torque_interface_from(torque_interface);
            raise_if_error(model.dynamics(state_vector(model, q, Field::q), state_vector(model, dq, Field::dq), at));
            return std::make_tuple(Eigen::MatrixXd(at.M), Eigen::MatrixXd(at.Mdot), Eigen::VectorXd(at.n),
                                   Eigen::VectorXd(at.dn_dq_dq), Eigen::MatrixXd(at.dn_dv));
          },
          "q"_a, "dq"_a, "torque_interface"_a = 0,
          "(M, Mdot, n, dn_r/dq dq, dn/d(dq)) at (q [rad], dq [rad/s]), n_r the share of n whose rate "
          "the interface limits (robot_model.hpp).")
      .def(
          "end_effector",
          [](Model& model, const Eigen::VectorXd& q) {
            ModelState<Dynamic> at(model.dofs());
            raise_if_error(model.end_effector(state_vector(model, q, Field::q), at));
            return std::make_tuple(Eigen::Vector3d(at.ee_position), Eigen::MatrixXd(at.ee_jacobian));
          },
          "q"_a, "(position [m], translational Jacobian LOCAL_WORLD_ALIGNED [m/rad]) of the end effector.")
      .def(
          "forward_dynamics",
          [](Model& model, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& tau) {
            Vector<Dynamic> ddq(model.dofs());
            raise_if_error(model.forward_dynamics(state_vector(model, q, Field::q), state_vector(model, dq, Field::dq),
                                                  state_vector(model, tau, Field::tau), ddq));
            return Eigen::VectorXd(ddq);
          },
          "q"_a, "dq"_a, "tau"_a, "Joint acceleration under tau [Nm] (ABA) [rad/s^2].");

  auto pass = nb::class_<Pass>(m, "CoreModelPass", "The joint-space stops planned with the robot model (model_pass.hpp).")
                  .def(nb::init<Index>(), "dofs"_a)
                  .def_prop_ro("planner_calls", &Pass::planner_calls, "planner calls of the last plan")
                  .def_prop_ro("model_evaluations", &Pass::model_evaluations, "model evaluations of the last plan")
                  .def_static(
                      "instants",
                      [](const KnotPlan<Dynamic>& p) {
                        double t[kMaxModelInstants];
                        return std::vector<double>(t, t + model_instants(p, t));
                      },
                      "plan"_a, "where the model is evaluated along a knot plan [s]")
                  .def_static(
                      "instants",
                      [](const DirectPlan<Dynamic>& p) {
                        double t[kMaxModelInstants];
                        return std::vector<double>(t, t + model_instants(p, t));
                      },
                      "plan"_a, "where the model is evaluated along a direct stop [s]");
  def_pass_plan<DirectPlanner<Dynamic>, DirectPlan<Dynamic>>(pass);
  def_pass_plan<CriticalPlanner<Dynamic>, KnotPlan<Dynamic>>(pass);
}

}  // namespace modalbrake::python
