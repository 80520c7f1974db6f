// modalbrake._core.CoreStopModel: what a robot model adds to a joint-space stop
// (stop_model.hpp), filled from Python (modalbrake/stop_model.py) and passed to plan().
#include <nanobind/eigen/dense.h>

#include "bindings.hpp"
#include "modalbrake/input_check.hpp"
#include "modalbrake/stop_model.hpp"

namespace modalbrake::python {

void bind_stop_model(nanobind::module_& m) {
  namespace nb = nanobind;
  using namespace nanobind::literals;
  using Model = StopModel<Eigen::Dynamic>;
  nb::class_<Model>(m, "CoreStopModel",
                    "What a robot model adds to a joint-space stop (C++ StopModel): up to 6 instants "
                    "and the rate of n and the reserve at the trigger.")
      .def(nb::init<Index>(), "dofs"_a)
      .def(
          "add",
          [](Model& model, double t, const Eigen::MatrixXd& M, const Eigen::MatrixXd& Mdot, const Eigen::VectorXd& n,
             const Eigen::VectorXd& dtau_shift, const Eigen::MatrixXd& dn_dv, const Eigen::VectorXd& dtau_reserve) {
            const Index dofs = model.dtau_reserve.size();
            if (model.instants >= Model::kMaxInstants)
              raise_if_error(make_error(Result::ErrorWrongSize, Field::instants, -1, -1, model.instants + 1,
                                        Model::kMaxInstants));
            ModelInstant<Eigen::Dynamic>& at = model.instant[model.instants];
            const int k = model.instants;
            auto sized = [k](InputError e) {  // a size error names the instant
              e.instant = k;
              raise_if_error(e);
            };
            sized(check_square(M, dofs, Field::M));
            sized(check_square(Mdot, dofs, Field::Mdot));
            sized(check_size(n, dofs, Field::n));
            sized(check_size(dtau_shift, dofs, Field::dtau_shift));
            sized(check_square(dn_dv, dofs, Field::dn_dv));
            sized(check_size(dtau_reserve, dofs, Field::dtau_reserve));
            at.t = t;
            at.M = M;
            at.Mdot = Mdot;
            at.n = n;
            at.dtau_shift = dtau_shift;
            at.dn_dv = dn_dv;
            at.dtau_reserve = dtau_reserve;
            ++model.instants;
          },
          "t"_a, "M"_a, "Mdot"_a, "n"_a, "dtau_shift"_a, "dn_dv"_a, "dtau_reserve"_a,
          "Appends an instant: t [s], M [kg m^2], Mdot [kg m^2/s], n [Nm], dtau_shift [Nm/s], dn_dv "
          "[Nm s/rad], dtau_reserve [Nm/s].")
      .def_prop_ro("instants", [](const Model& model) { return model.instants; }, "how many instants")
      .def_rw("timed", &Model::timed, "whether each instant holds around its t (else anywhere)")
      .def_prop_rw(
          "dtau_reserve", [](const Model& model) { return Eigen::VectorXd(model.dtau_reserve); },
          [](Model& model, const Eigen::VectorXd& x) {
            model.dtau_reserve = to_core(x, model.dtau_reserve.size(), Field::dtau_reserve);
          },
          "torque rate kept free at the trigger [Nm/s]")
      .def_prop_rw(
          "dtau_shift", [](const Model& model) { return Eigen::VectorXd(model.dtau_shift); },
          [](Model& model, const Eigen::VectorXd& x) {
            model.dtau_shift = to_core(x, model.dtau_reserve.size(), Field::dtau_shift);
          },
          "the rate of n at the trigger at zero acceleration, signed [Nm/s]")
      .def_prop_rw(
          "dn_dv", [](const Model& model) { return Eigen::MatrixXd(model.dn_dv); },
          [](Model& model, const Eigen::MatrixXd& A) { model.dn_dv = to_core(A, model.dtau_reserve.size(), Field::dn_dv); },
          "how the rate of n grows with the acceleration at the trigger [Nm s/rad]");
}

}  // namespace modalbrake::python
