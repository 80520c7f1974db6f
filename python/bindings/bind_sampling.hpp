#pragma once
// What every plan class exposes to Python the same way: the state at the trigger as a
// BrakeInput, a robot model's DirectModel, the stop protocol (duration, flags, q0, q_stop,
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

/// A per-instant argument (one vector or matrix per mass matrix of M_path, or none) into `into`.
template <class Value, class Core>
void set_path(Index dofs, const std::vector<Value>& path, size_t instants, Field field, Core* into) {
  if (!path.empty() && path.size() != instants)
    raise_if_error(make_error(Result::ErrorWrongSize, field, -1, -1, double(path.size()), double(instants)));
  for (size_t k = 0; k < path.size(); ++k) into[k] = to_core(path[k], dofs, field);
}

/// The DirectModel arguments of a joint-space planner's plan(), as Python passes them.
struct ModelArguments {
  std::vector<Eigen::MatrixXd> M_path;
  std::optional<Eigen::VectorXd> dtau_reserve, M_path_times;
  std::vector<Eigen::VectorXd> dtau_reserve_path;
  std::optional<Eigen::VectorXd> dtau_shift;
  std::vector<Eigen::VectorXd> dtau_shift_path;
  std::optional<Eigen::MatrixXd> dn_dv;
  std::vector<Eigen::MatrixXd> dn_dv_path, Mdot_path;
};

/// DirectModel from the Python arguments (up to kMaxMassMatrices mass matrices, and
/// optionally the time of each along the stop, the torque rate to keep free there, the
/// rate of n, signed, and how it grows with ddq, at the trigger and there, and Mdot there).
inline DirectModel<Eigen::Dynamic> make_model(Index dofs, const ModelArguments& a) {
  const auto& M_path = a.M_path;
  const auto& M_path_times = a.M_path_times;
  DirectModel<Eigen::Dynamic> model(dofs);
  if (M_path.size() > size_t(DirectModel<Eigen::Dynamic>::kMaxMassMatrices))
    raise_if_error(make_error(Result::ErrorWrongSize, Field::M_path, -1, -1, double(M_path.size()),
                              DirectModel<Eigen::Dynamic>::kMaxMassMatrices));
  for (const auto& Mk : M_path) model.M[model.mass_matrices++] = to_core(Mk, dofs, Field::M_path);
  if (M_path_times) {
    if (size_t(M_path_times->size()) != M_path.size())
      raise_if_error(make_error(Result::ErrorWrongSize, Field::M_path, -1, -1, double(M_path_times->size()),
                                double(M_path.size())));
    for (Index k = 0; k < M_path_times->size(); ++k) model.t[k] = (*M_path_times)[k];
  }
  set_path(dofs, a.dtau_reserve_path, M_path.size(), Field::dtau_reserve, model.dtau_reserve_path);
  set_path(dofs, a.dtau_shift_path, M_path.size(), Field::dtau_shift, model.dtau_shift_path);
  set_path(dofs, a.dn_dv_path, M_path.size(), Field::dn_dv, model.dn_dv_path);
  set_path(dofs, a.Mdot_path, M_path.size(), Field::Mdot_path, model.Mdot_path);
  if (a.dtau_reserve) model.dtau_reserve = to_core(*a.dtau_reserve, dofs, Field::dtau_reserve);
  if (a.dtau_shift) model.dtau_shift = to_core(*a.dtau_shift, dofs, Field::dtau_shift);
  if (a.dn_dv) model.dn_dv = to_core(*a.dn_dv, dofs, Field::dn_dv);
  return model;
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
/// class: constructed from the limits, `method` its name, and plan(q, dq, ddq, M, Mdot, n, M_path, dtau_reserve,
/// M_path_times, dtau_reserve_path, dtau_shift, dtau_shift_path, dn_dv, dn_dv_path,
/// Mdot_path) -> Plan, the model arguments as in DirectModel.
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
             std::vector<Eigen::MatrixXd> M_path, std::optional<Eigen::VectorXd> dtau_reserve,
             std::optional<Eigen::VectorXd> M_path_times, std::vector<Eigen::VectorXd> dtau_reserve_path,
             std::optional<Eigen::VectorXd> dtau_shift, std::vector<Eigen::VectorXd> dtau_shift_path,
             std::optional<Eigen::MatrixXd> dn_dv, std::vector<Eigen::MatrixXd> dn_dv_path,
             std::vector<Eigen::MatrixXd> Mdot_path) {
            const Index dofs = planner.planner().limits().dofs();
            const BrakeInput<Eigen::Dynamic> in = make_input(dofs, q, dq, ddq, M, Mdot, n);
            const DirectModel<Eigen::Dynamic> model = make_model(
                dofs, ModelArguments{std::move(M_path), std::move(dtau_reserve), std::move(M_path_times),
                                     std::move(dtau_reserve_path), std::move(dtau_shift), std::move(dtau_shift_path),
                                     std::move(dn_dv), std::move(dn_dv_path), std::move(Mdot_path)});
            Plan plan(dofs);
            raise_if_error(planner.plan(in, model, plan));
            return plan;
          },
          "q"_a, "dq"_a, "ddq"_a, "M"_a, "Mdot"_a, "n"_a, "M_path"_a = std::vector<Eigen::MatrixXd>(),
          "dtau_reserve"_a = nb::none(), "M_path_times"_a = nb::none(),
          "dtau_reserve_path"_a = std::vector<Eigen::VectorXd>(), "dtau_shift"_a = nb::none(),
          "dtau_shift_path"_a = std::vector<Eigen::VectorXd>(), "dn_dv"_a = nb::none(),
          "dn_dv_path"_a = std::vector<Eigen::MatrixXd>(), "Mdot_path"_a = std::vector<Eigen::MatrixXd>(),
          "Plans the stop from the state at the trigger; M_path (up to 4 mass matrices along the stop), "
          "dtau_reserve [Nm/s], M_path_times [s] (when along the stop each holds), dtau_reserve_path [Nm/s] "
          "(the torque rate to keep free at each of those instants), dtau_shift and dtau_shift_path [Nm/s] "
          "(the rate of n, signed, at the trigger and at each instant), dn_dv and dn_dv_path [Nm s/rad] (how "
          "it grows with ddq there) and Mdot_path [kg m^2/s] (Mdot at each instant) as in DirectModel. Runs "
          "without the GIL.");
}

}  // namespace modalbrake::python
