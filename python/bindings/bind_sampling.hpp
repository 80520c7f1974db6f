#pragma once
// What every plan class exposes to Python the same way: the state at the trigger as a
// BrakeInput, the stop protocol (duration, flags, q0, q_stop,
// M, sample, sample_many), and the joint-space planners' constructor and plan().
#include <optional>
#include <tuple>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "bindings.hpp"
#include "modalbrake/brake_io.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/stop_model.hpp"

namespace modalbrake::python {

using Samples = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// The trigger state from NumPy arrays, every size checked against `dofs`.
inline BrakeInput<Eigen::Dynamic> make_input(Index dofs, const Eigen::VectorXd& q, const Eigen::VectorXd& dq,
                                             const Eigen::VectorXd& ddq, const Eigen::MatrixXd& M,
                                             const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n) {
  BrakeInput<Eigen::Dynamic> in(dofs);
  in.q = to_core(q, dofs, Field::q);
  in.dq = to_core(dq, dofs, Field::dq);
  in.ddq = to_core(ddq, dofs, Field::ddq);
  in.M = to_core(M, dofs, Field::M);
  in.Mdot = to_core(Mdot, dofs, Field::Mdot);
  in.n = to_core(n, dofs, Field::n);
  return in;
}

/// Adds `sample(t)` and `sample_many(ts)` to the binding of any plan class with
/// `dofs()` and `sample(t, BrakeSample&)`; `sample_doc` says what its tau is.
template <class Plan, class Class>
void def_sampling(Class& cls, const char* sample_doc) {
  using namespace nanobind::literals;
  cls.def(
         "sample",
         [](const Plan& p, double t) {
           BrakeSample<Eigen::Dynamic> x(p.dofs());
           p.sample(t, x);
           return std::make_tuple(x.q, x.dq, x.ddq, x.dddq, x.tau);
         },
         "t"_a, sample_doc)
      .def(
          "sample_many",
          [](const Plan& p, const Eigen::VectorXd& ts) {
            const Index n = p.dofs(), k = ts.size();
            Samples q(k, n), dq(k, n), ddq(k, n), dddq(k, n), tau(k, n);
            BrakeSample<Eigen::Dynamic> x(n);
            for (Index r = 0; r < k; ++r) {
              p.sample(ts[r], x);
              q.row(r) = x.q.transpose(); dq.row(r) = x.dq.transpose(); ddq.row(r) = x.ddq.transpose();
              dddq.row(r) = x.dddq.transpose(); tau.row(r) = x.tau.transpose();
            }
            return std::make_tuple(q, dq, ddq, dddq, tau);
          },
          "ts"_a, "sample() at every time in ts: arrays of shape (len(ts), dofs).");
}

/// Adds the stop protocol to the binding of a plan class: its trigger-to-rest fields,
/// `sample(t)` and `sample_many(ts)`.
template <class Plan, class Class>
void def_stop_protocol(Class& cls) {
  cls.def_ro("duration", &Plan::duration, "trigger to rest [s]")
      .def_ro("flags", &Plan::flags, "PlanFlag bits")
      .def_ro("q0", &Plan::q0, "position at the trigger [rad]")
      .def_ro("q_stop", &Plan::q_stop, "predicted rest position [rad]")
      .def_ro("M", &Plan::M, "mass matrix at the trigger [kg m^2]");
  def_sampling<Plan>(cls, "(q, dq, ddq, dddq, tau) at t [s] after the trigger; tau = M(q0) ddq [Nm].");
}

/// Binds a joint-space planner (DirectPlanner, CriticalPlanner) as `name` and returns its
/// class: constructed from the limits, `method` its name, and plan(q, dq, ddq, M, Mdot, n,
/// model) -> Plan, `model` a CoreStopModel or None (M frozen at the trigger).
template <class Core, class Plan>
nanobind::class_<SharedPlanner<Core>> def_joint_space_planner(nanobind::module_& m, const char* name, const char* doc,
                                                              const char* method) {
  namespace nb = nanobind;
  using namespace nanobind::literals;
  using Planner = SharedPlanner<Core>;
  return nb::class_<Planner>(m, name, doc)
      .def(nb::init<const JointLimits<Eigen::Dynamic>&>(), "limits"_a)
      .def_prop_ro("method", [method](const Planner&) { return std::string(method); })
      .def(
          "plan",
          [](Planner& planner, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq,
             const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n,
             const StopModel<Eigen::Dynamic>* model) {
            const Index dofs = planner.planner().limits().dofs();
            const BrakeInput<Eigen::Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
            Plan plan(dofs);
            raise_if_error(model == nullptr ? planner.plan(in, plan) : planner.plan(in, *model, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "model"_a = nb::none(),
          "Plans the stop from the state at the trigger, with what a robot model adds (a "
          "CoreStopModel; None: M frozen at the trigger). Runs without the GIL.");
}

}  // namespace modalbrake::python
