// The only translation unit that compiles Pinocchio (see pinocchio_model.hpp).
#include "modalbrake/pinocchio/pinocchio_model.hpp"

#include <algorithm>
#include <exception>
#include <utility>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include "modalbrake/input_check.hpp"

namespace modalbrake::pinocchio {

namespace pin = ::pinocchio;

struct PinocchioModel::Impl {
  pin::Model model;
  pin::Data data;
  pin::FrameIndex ee_id = 0;
  std::string ee_frame;
  std::vector<std::string> joint_names;
  std::vector<int> moving_joints;
  Eigen::VectorXd q_locked;
  // Pinocchio's own vector types, sized once: the state is copied in before each call.
  Eigen::VectorXd q, v, a, zero;
  Eigen::MatrixXd J;  // 6 x nv frame Jacobian
  pin::Motion gravity;  // the model's own: set to zero for the passes without gravity

  Impl(pin::Model reduced, pin::FrameIndex ee)
      : model(std::move(reduced)), data(model), ee_id(ee), gravity(model.gravity) {
    q.setZero(model.nq);
    v.setZero(model.nv);
    a.setZero(model.nv);
    zero.setZero(model.nv);
    J.setZero(6, model.nv);
  }

  /// Copies q, or (q, dq), into Pinocchio's vectors after checking them.
  template <class V>
  InputError load(const V& q_in) noexcept {
    if (auto e = check_vector(q_in, model.nq, Field::q); !e) return e;
    q = q_in;
    return {};
  }
  template <class V>
  InputError load(const V& q_in, const V& dq_in) noexcept {
    if (auto e = load(q_in); !e) return e;
    if (auto e = check_vector(dq_in, model.nv, Field::dq); !e) return e;
    v = dq_in;
    return {};
  }

  /// PinocchioModel::dynamics, for any joint count.
  template <int N>
  InputError dynamics(const Vector<N>& q_in, const Vector<N>& dq_in, ModelState<N>& out) noexcept {
    if (auto e = load(q_in, dq_in); !e) return e;
    if (out.dofs() != model.nv)
      return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(model.nv));
    // One RNEA-derivative pass at zero acceleration gives M (its upper triangle), n (the
    // torque it computes) and n's partial derivatives. n's velocity part is the quadratic
    // form dq' Gamma_i dq of the Christoffel symbols, so dn/d(dq) = 2 C and
    // Mdot = C + C^T is its symmetric part: no CRBA, Coriolis-matrix or NLE pass. Without
    // gravity's rate, the pass runs without gravity (n_r = C dq and its derivatives) and
    // g(q), a plain gravity pass, completes n: cheaper than g's derivative.
    const bool without_gravity = out.rated_torque == TorqueInterface::WithoutGravity;
    if (without_gravity) model.gravity.setZero();
    pin::computeRNEADerivatives(model, data, q, v, zero);
    model.gravity = gravity;
    out.M.template triangularView<Eigen::Upper>() = data.M;
    out.M.template triangularView<Eigen::StrictlyLower>() = data.M.transpose();
    out.n = data.tau;
    if (rate_carries_coriolis(out.rated_torque))
      out.dn_dq_dq.noalias() = data.dtau_dq * v;
    else
      out.dn_dq_dq.setZero();
    out.dn_dv = data.dtau_dv;
    out.Mdot = 0.5 * (out.dn_dv + out.dn_dv.transpose());
    if (without_gravity) out.n += pin::computeGeneralizedGravity(model, data, q);
    return {};
  }
};

namespace {

std::string reduce(const pin::Model& full, const ModelSpec& spec, std::unique_ptr<PinocchioModel::Impl>& out) {
  std::vector<int> arm;
  for (pin::JointIndex j = 1; j < pin::JointIndex(full.njoints); ++j)
    if (full.names[j].find("finger") == std::string::npos) arm.push_back(int(j));
  const std::vector<int> moving = spec.moving_joints.empty() ? arm : spec.moving_joints;
  if (moving.empty()) return "moving_joints is empty: at least one joint must move";
  for (size_t k = 0; k < moving.size(); ++k) {
    const int j = moving[k];
    if (k > 0 && j <= moving[k - 1]) return "moving_joints must be strictly increasing";
    if (j < 1 || j >= int(full.njoints))
      return "moving joint " + std::to_string(j) + " does not exist: " + full.name + " has joints 1-" +
             std::to_string(full.njoints - 1);
    if (full.nqs[size_t(j)] != 1 || full.nvs[size_t(j)] != 1)
      return "moving joint " + std::to_string(j) + " (" + full.names[size_t(j)] +
             ") is not a 1-DoF revolute or prismatic joint";
  }
  Eigen::VectorXd q_locked;
  if (spec.locked_configuration.empty()) {
    q_locked = pin::neutral(full).cwiseMax(full.lowerPositionLimit).cwiseMin(full.upperPositionLimit);
  } else {
    if (int(spec.locked_configuration.size()) != full.nq)
      return "locked_configuration has size " + std::to_string(spec.locked_configuration.size()) + ", expected " +
             std::to_string(full.nq);
    q_locked = Eigen::Map<const Eigen::VectorXd>(spec.locked_configuration.data(), full.nq);
    if (!q_locked.allFinite()) return "locked_configuration must be finite [rad]";
  }
  std::vector<pin::JointIndex> locked;
  for (pin::JointIndex j = 1; j < pin::JointIndex(full.njoints); ++j)
    if (std::find(moving.begin(), moving.end(), int(j)) == moving.end()) locked.push_back(j);

  pin::Model reduced;
  pin::buildReducedModel(full, locked, q_locked, reduced);
  std::string ee = spec.ee_frame;
  if (ee.empty()) {
    for (const auto& f : reduced.frames)
      if (f.type == pin::FrameType::BODY) ee = f.name;
  }
  if (!reduced.existFrame(ee)) return "ee_frame '" + ee + "' is not a frame of " + full.name;
  if (spec.has_payload) {
    const Payload& p = spec.payload;
    if (!(std::isfinite(p.mass) && p.mass >= 0.0) || !p.com.allFinite() || !p.inertia.allFinite())
      return "payload mass, com and inertia must be finite, mass >= 0";
    if ((p.inertia - p.inertia.transpose()).cwiseAbs().maxCoeff() > 1e-12 * std::max(1.0, p.inertia.cwiseAbs().maxCoeff()))
      return "payload inertia is not symmetric";
    // Added in the full model, so locking merges it into the moving joint that carries it.
    pin::Model loaded(full);
    const pin::Frame& frame = loaded.frames[loaded.getFrameId(ee)];
    loaded.appendBodyToJoint(frame.parentJoint, pin::Inertia(p.mass, p.com, pin::Symmetric3(p.inertia)),
                             frame.placement);
    reduced = pin::Model();
    pin::buildReducedModel(loaded, locked, q_locked, reduced);
  }
  const pin::FrameIndex ee_id = reduced.getFrameId(ee);
  out = std::make_unique<PinocchioModel::Impl>(std::move(reduced), ee_id);
  out->ee_frame = ee;
  out->moving_joints = moving;
  for (int j : moving) out->joint_names.push_back(full.names[size_t(j)]);
  out->q_locked = q_locked;
  return {};
}

}  // namespace


PinocchioModel::PinocchioModel(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
PinocchioModel::~PinocchioModel() = default;

LoadResult PinocchioModel::from_urdf_file(const std::string& path, const ModelSpec& spec) noexcept {
  LoadResult result;
  try {
    pin::Model full;
    pin::urdf::buildModel(path, full);
    std::unique_ptr<Impl> impl;
    result.error = reduce(full, spec, impl);
    if (result.error.empty()) result.model.reset(new PinocchioModel(std::move(impl)));
  } catch (const std::exception& e) {
    result.error = "URDF file '" + path + "': " + e.what();
  }
  return result;
}

LoadResult PinocchioModel::from_urdf_xml(const std::string& xml, const ModelSpec& spec) noexcept {
  LoadResult result;
  try {
    pin::Model full;
    pin::urdf::buildModelFromXML(xml, full);
    std::unique_ptr<Impl> impl;
    result.error = reduce(full, spec, impl);
    if (result.error.empty()) result.model.reset(new PinocchioModel(std::move(impl)));
  } catch (const std::exception& e) {
    result.error = std::string("URDF text: ") + e.what();
  }
  return result;
}

Index PinocchioModel::dofs() const noexcept { return impl_->model.nv; }

InputError PinocchioModel::dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                    ModelState<Dynamic>& out) noexcept {
  return impl_->dynamics(q, dq, out);
}

template <int N>
InputError PinocchioModel::dynamics(const Vector<N>& q, const Vector<N>& dq, ModelState<N>& out) noexcept {
  return impl_->dynamics(q, dq, out);
}

template InputError PinocchioModel::dynamics<3>(const Vector<3>&, const Vector<3>&, ModelState<3>&) noexcept;
template InputError PinocchioModel::dynamics<6>(const Vector<6>&, const Vector<6>&, ModelState<6>&) noexcept;
template InputError PinocchioModel::dynamics<7>(const Vector<7>&, const Vector<7>&, ModelState<7>&) noexcept;

InputError PinocchioModel::end_effector(const Vector<Dynamic>& q, ModelState<Dynamic>& out) noexcept {
  Impl& m = *impl_;
  if (auto e = m.load(q); !e) return e;
  if (out.dofs() != m.model.nv)
    return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(out.dofs()), double(m.model.nv));
  m.J.setZero();
  pin::computeFrameJacobian(m.model, m.data, m.q, m.ee_id, pin::LOCAL_WORLD_ALIGNED, m.J);
  out.ee_position = m.data.oMf[m.ee_id].translation();
  out.ee_jacobian = m.J.topRows<3>();
  return {};
}

InputError PinocchioModel::gravity(const Vector<Dynamic>& q, Vector<Dynamic>& g) noexcept {
  Impl& m = *impl_;
  if (auto e = m.load(q); !e) return e;
  if (g.size() != m.model.nv)
    return make_error(Result::ErrorWrongSize, Field::None, -1, -1, double(g.size()), double(m.model.nv));
  g = pin::computeGeneralizedGravity(m.model, m.data, m.q);
  return {};
}

InputError PinocchioModel::forward_dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                            const Vector<Dynamic>& tau, Vector<Dynamic>& ddq) noexcept {
  Impl& m = *impl_;
  if (auto e = m.load(q, dq); !e) return e;
  if (auto e = check_vector(tau, m.model.nv, Field::tau); !e) return e;
  m.a = tau;
  ddq = pin::aba(m.model, m.data, m.q, m.v, m.a, pin::Convention::LOCAL);
  return {};
}

const std::vector<std::string>& PinocchioModel::joint_names() const noexcept { return impl_->joint_names; }
const std::vector<int>& PinocchioModel::moving_joints() const noexcept { return impl_->moving_joints; }
const std::string& PinocchioModel::ee_frame() const noexcept { return impl_->ee_frame; }
const Eigen::VectorXd& PinocchioModel::locked_configuration() const noexcept { return impl_->q_locked; }

}  // namespace modalbrake::pinocchio
