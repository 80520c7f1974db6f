#pragma once
/// The robot model of the core (model/robot_model.hpp) on Pinocchio: a URDF reduced to
/// its moving joints, the others locked at a given configuration (their bodies merged
/// into their parents, so M is the full M restricted to the moving joints), with an
/// optional payload at the end effector. The same model as python/modalbrake/robot.py.
/// Pinocchio stays behind this header (one .cpp compiles it), so users of the model
/// compile against Eigen only.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modalbrake/model/robot_model.hpp"

namespace modalbrake::pinocchio {

/// A rigid payload fixed to the end-effector frame.
struct Payload {
  double mass = 0.0;                                        ///< [kg]
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            ///< centre of mass, end-effector frame [m]
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();        ///< about the centre of mass, end-effector axes [kg m^2]
};

/// How the URDF is reduced.
struct ModelSpec {
  /// 1-based, strictly increasing numbers of the joints that move (URDF order of the
  /// actuated joints), each 1-DoF; empty: every joint whose name does not contain "finger".
  std::vector<int> moving_joints;
  /// Full configuration (nq of the URDF model) [rad] at which the other joints are
  /// locked; empty: the neutral configuration clipped into the position limits.
  std::vector<double> locked_configuration;
  /// End-effector frame; empty: the last body frame of the reduced model.
  std::string ee_frame;
  bool has_payload = false;
  Payload payload;  ///< added to the body of the end-effector frame's parent joint before locking
};

class PinocchioModel;

/// What the factories give: a model, or a one-line reason (never an exception).
struct LoadResult {
  std::unique_ptr<PinocchioModel> model;
  std::string error;  ///< empty when `model` is set
  [[nodiscard]] explicit operator bool() const noexcept { return model != nullptr; }
};

class PinocchioModel final : public RobotModel<Dynamic> {
 public:
  /// Loads a fixed-base robot from a URDF file. Not real-time safe (allocates).
  [[nodiscard]] static LoadResult from_urdf_file(const std::string& path, const ModelSpec& spec) noexcept;
  /// The same from the URDF text itself.
  [[nodiscard]] static LoadResult from_urdf_xml(const std::string& xml, const ModelSpec& spec) noexcept;

  ~PinocchioModel() override;
  PinocchioModel(const PinocchioModel&) = delete;
  PinocchioModel& operator=(const PinocchioModel&) = delete;

  [[nodiscard]] Index dofs() const noexcept override;
  [[nodiscard]] InputError dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                    ModelState<Dynamic>& out) noexcept override;
  /// The same for a fixed joint count N (3, 6 or 7, as the planners compiled into the
  /// library: instantiations.hpp), so that ModelPass<N> of a CriticalPlanner<N> evaluates
  /// the model without converting the state. Real-time safe.
  template <int N>
  [[nodiscard]] InputError dynamics(const Vector<N>& q, const Vector<N>& dq, ModelState<N>& out) noexcept;
  [[nodiscard]] InputError end_effector(const Vector<Dynamic>& q, ModelState<Dynamic>& out) noexcept override;

  /// The gravity torque g(q) [Nm], the share of n that a robot which compensates gravity
  /// itself adds to the command (Franka: torque_interface.hpp). Real-time safe.
  [[nodiscard]] InputError gravity(const Vector<Dynamic>& q, Vector<Dynamic>& g) noexcept;
  /// The joint acceleration under joint torques tau [Nm] at (q, dq) (Pinocchio's ABA)
  /// [rad/s^2]: the plant of a simulation. Real-time safe.
  [[nodiscard]] InputError forward_dynamics(const Vector<Dynamic>& q, const Vector<Dynamic>& dq,
                                            const Vector<Dynamic>& tau, Vector<Dynamic>& ddq) noexcept;

  [[nodiscard]] const std::vector<std::string>& joint_names() const noexcept;  ///< of the moving joints
  [[nodiscard]] const std::vector<int>& moving_joints() const noexcept;        ///< 1-based, full model
  [[nodiscard]] const std::string& ee_frame() const noexcept;
  [[nodiscard]] const Eigen::VectorXd& locked_configuration() const noexcept;  ///< full model [rad]

  struct Impl;  ///< Pinocchio's model and data (defined in the .cpp)

 private:
  explicit PinocchioModel(std::unique_ptr<Impl> impl) noexcept;
  std::unique_ptr<Impl> impl_;
};

}  // namespace modalbrake::pinocchio
