// The braking planner and its plan (planner.hpp).
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include "bindings.hpp"
#include "modalbrake/instantiations.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using VectorX = Vector<Dynamic>;
using MatrixX = Matrix<Dynamic>;
using Planner = BrakePlanner<Dynamic>;
using Plan = BrakePlan<Dynamic>;
using Samples = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void bind_planner(nb::module_& m) {
  nb::class_<Plan>(m, "CoreBrakePlan", "A planned synchronised modal stop (M frozen at the trigger).")
      .def_ro("duration", &Plan::duration, "trigger to rest [s]")
      .def_ro("flags", &Plan::flags, "PlanFlag bits")
      .def_ro("q0", &Plan::q0, "position at the trigger [rad]")
      .def_ro("q_stop", &Plan::q_stop, "predicted rest position [rad]")
      .def_ro("Q", &Plan::Q, "modal directions at the trigger")
      .def_ro("M", &Plan::M, "mass matrix at the trigger [kg m^2]")
      .def_ro("m", &Plan::m, "modal masses [kg m^2]")
      .def_ro("dq_Q0", &Plan::dq_Q0, "modal velocity at the trigger [rad/s]")
      .def_ro("ddq_Q0", &Plan::ddq_Q0, "modal acceleration at the trigger [rad/s^2]")
      .def_prop_ro("method", [](const Plan& p) { return std::string(to_string(p.method)); },
                   "modal limits actually used")
      .def_prop_ro("braking_slopes", [](const Plan& p) {
            VectorX a(p.dofs());
            for (Index i = 0; i < p.dofs(); ++i) a[i] = p.profiles[size_t(i)].a_b;
            return a;
          }, "modal braking slope a_b per coordinate [rad/s^2]")
      .def(
          "sample",
          [](const Plan& p, double t) {
            BrakeSample<Dynamic> x(p.dofs());
            p.sample(t, x);
            return std::make_tuple(x.q, x.dq, x.ddq, x.dddq, x.tau);
          },
          "t"_a, "(q, dq, ddq, dddq, tau) at t [s] after the trigger; tau = M(q0) ddq [Nm].")
      .def(
          "sample_many",
          [](const Plan& p, const Eigen::VectorXd& ts) {
            const Index n = p.dofs(), k = ts.size();
            Samples q(k, n), dq(k, n), ddq(k, n), dddq(k, n), tau(k, n);
            BrakeSample<Dynamic> x(n);
            for (Index r = 0; r < k; ++r) {
              p.sample(ts[r], x);
              q.row(r) = x.q.transpose(); dq.row(r) = x.dq.transpose(); ddq.row(r) = x.ddq.transpose();
              dddq.row(r) = x.dddq.transpose(); tau.row(r) = x.tau.transpose();
            }
            return std::make_tuple(q, dq, ddq, dddq, tau);
          },
          "ts"_a, "sample() at every time in ts: arrays of shape (len(ts), dofs).");

  nb::class_<Planner>(m, "CoreBrakePlanner", "Plans synchronised modal stops (real-time core).")
      .def(
          "__init__",
          [](Planner* self, const JointLimits<Dynamic>& limits, const std::string& method) {
            LimitsMethod parsed;
            if (!parse(method.c_str(), parsed))
              throw nb::value_error(("method must be 'conservative', 'optimized' or 'orthant', not '" + method + "'").c_str());
            new (self) Planner(limits, parsed);
          },
          "limits"_a, "method"_a = "conservative")
      .def_prop_ro("method", [](const Planner& p) { return std::string(to_string(p.method())); })
      .def(
          "plan",
          [](Planner& planner, const Eigen::VectorXd& q, const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq,
             const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n) {
            const Index dofs = planner.limits().dofs();
            BrakeInput<Dynamic> in(dofs);
            in.q = to_core(q, dofs, Field::q);
            in.dq = to_core(dq, dofs, Field::dq);
            in.ddq = to_core(ddq, dofs, Field::ddq);
            in.M = to_core(M, dofs, Field::M);
            in.Mdot = to_core(Mdot, dofs, Field::Mdot);
            in.n = to_core(n, dofs, Field::n);
            Plan plan(dofs);
            raise_if_error(planner.plan(in, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "Plans the stop from the state at the trigger.");
}

}  // namespace modalbrake::python
