// The stop on a path (path/): the path's dynamics precomputed with the Pinocchio model,
// its planner and its plan.
#include <chrono>
#include <vector>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <nanobind/stl/tuple.h>

#include "bind_sampling.hpp"
#include "modalbrake/path/path_stop.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace modalbrake::python {

using Path = JointPath<Dynamic>;
using Dynamics = PathDynamics<Dynamic>;
using Planner = PathStopPlanner<Dynamic>;
using Plan = PathPlan<Dynamic>;

namespace {

/// The samples (s: k, q, dq_ds, ddq_ds2: k x dofs) as a JointPath, sizes checked.
Path make_path(Index dofs, const Eigen::VectorXd& s, const Samples& q, const Samples& dq, const Samples& ddq) {
  const Index k = s.size();
  if (k < 2 || k > kMaxPathSamples)
    raise_if_error(make_error(Result::ErrorWrongSize, Field::path_s, -1, -1, double(k),
                              k < 2 ? 2.0 : double(kMaxPathSamples)));
  for (auto [a, f] : {std::pair{&q, Field::path_q}, {&dq, Field::path_dq_ds}, {&ddq, Field::path_ddq_ds2}})
    if (a->rows() != k || a->cols() != dofs)
      raise_if_error(make_error(Result::ErrorWrongSize, f, -1, -1, double(a->size()), double(k * dofs)));
  Path path(checked_dofs<Dynamic>(dofs));
  path.samples = int(k);
  for (Index i = 0; i < k; ++i) {
    path.s[i] = s[i];
    path.q[i] = q.row(i).transpose();
    path.dq[i] = dq.row(i).transpose();
    path.ddq[i] = ddq.row(i).transpose();
  }
  return path;
}

}  // namespace

void bind_path(nb::module_& m) {
  m.attr("MAX_PATH_SAMPLES") = kMaxPathSamples;
  m.attr("PATH_LIMIT_TOLERANCE") = kPathLimitTolerance;
  m.attr("PATH_ENDS_BEFORE_REST") = unsigned(kPathEndsBeforeRest);
  m.attr("PATH_LIMIT_EXCEEDED") = unsigned(kPathLimitExceeded);

  nb::class_<Dynamics>(m, "CorePathDynamics",
                       "A joint path and the robot's torque terms along it, precomputed (path_dynamics.hpp).")
      .def(nb::init<Index>(), "dofs"_a)
      .def_prop_ro("dofs", &Dynamics::dofs)
      .def(
          "assign",
          [](Dynamics& d, const Eigen::VectorXd& s, const Samples& q, const Samples& dq, const Samples& ddq,
             pinocchio::PinocchioModel& model) {
            const Path path = make_path(d.dofs(), s, q, dq, ddq);
            raise_if_error(d.assign(path, model));
          },
          "s"_a, "q"_a, "dq_ds"_a, "ddq_ds2"_a, "model"_a,
          "Sets the path from its samples (s increasing; q, q', q'' of shape (len(s), dofs)) and evaluates "
          "the model along it.")
      .def(
          "evaluate",
          [](const Dynamics& d, double s) {
            PathPoint<Dynamic> p(d.dofs());
            d.path().evaluate(s, p);
            return std::make_tuple(Eigen::VectorXd(p.q), Eigen::VectorXd(p.dq), Eigen::VectorXd(p.ddq),
                                   Eigen::VectorXd(p.dddq));
          },
          "s"_a, "(q, q', q'', q''') of the path at s.")
      .def_prop_ro("begin", [](const Dynamics& d) { return d.path().begin(); })
      .def_prop_ro("end", [](const Dynamics& d) { return d.path().end(); });

  auto plan = nb::class_<Plan>(m, "CorePathPlan", "A stop along a path: s(t) to rest, q(t) = q(s(t)) (path_plan.hpp).")
                  .def_ro("duration", &Plan::duration, "trigger to rest [s]")
                  .def_ro("flags", &Plan::flags, "PlanFlag bits, with PATH_ENDS_BEFORE_REST and PATH_LIMIT_EXCEEDED")
                  .def_ro("q0", &Plan::q0, "position at the trigger [rad]")
                  .def_ro("q_stop", &Plan::q_stop, "predicted rest position [rad]")
                  .def_ro("peak_ratio", &Plan::peak_ratio, "largest ratio of a limited quantity to its limit")
                  .def_prop_ro("s_stop", &Plan::s_stop, "path parameter at rest")
                  .def_prop_ro("knot_times",
                               [](const Plan& p) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.t, p.knots)); },
                               "knot times of s(t) [s]")
                  .def_prop_ro("method", [](const Plan&) { return std::string("path"); })
                  .def(
                      "profile",
                      [](const Plan& p, double t) {
                        double s, v, a, j;
                        p.profile(t, s, v, a, j);
                        return std::make_tuple(s, v, a, j);
                      },
                      "t"_a, "(s, ds/dt, d2s/dt2, d3s/dt3) at t [s] after the trigger.");
  def_sampling<Plan>(plan, "(q, dq, ddq, dddq, tau) at t [s] after the trigger; tau is zero (the model's).");

  nb::class_<Planner>(m, "CorePathStopPlanner", "Plans stops on a path (path_stop.hpp).")
      .def(
          "__init__",
          [](Planner* self, const JointLimits<Dynamic>& limits, int torque_interface) {
            JointLimits<Dynamic> L(limits);
            L.torque_interface = torque_interface_from(torque_interface);
            new (self) Planner(L);
          },
          "limits"_a, "torque_interface"_a = 0)
      .def_prop_ro("torque_interface", [](const Planner& p) { return int(p.limits().torque_interface); })
      .def(
          "plan",
          [](Planner& planner, const Dynamics& dynamics, double s, double ds, double dds) {
            Plan out(planner.limits().dofs());
            raise_if_error(planner.plan(dynamics, PathState{s, ds, dds}, out));
            return out;
          },
          "dynamics"_a, "s"_a, "ds"_a, "dds"_a = 0.0,
          "The stop from (s, ds/dt, d2s/dt2) on the path of `dynamics`.")
      .def(
          "time_plans",
          [](Planner& planner, const Dynamics& dynamics, double s, double ds, double dds, int repeats) {
            Plan out(planner.limits().dofs());
            std::vector<double> seconds;
            for (int r = 0; r < repeats; ++r) {
              const auto started = std::chrono::steady_clock::now();
              const InputError e = planner.plan(dynamics, PathState{s, ds, dds}, out);
              seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
              raise_if_error(e);
            }
            return seconds;
          },
          "dynamics"_a, "s"_a, "ds"_a, "dds"_a, "repeats"_a,
          "Wall time [s] of each of `repeats` plan() calls in C++, into one plan allocated before (bench/).");
}

}  // namespace modalbrake::python
