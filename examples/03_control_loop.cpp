// Example 3 (C++): the limit-keeping stop inside a 1 kHz control loop.
//
// The Panda's joints 1, 2 and 4 move (the others locked at the ready pose), as in the
// study's setting s_2^cruise: every joint at 99 % of its speed limit, the brake
// triggered in the middle of the cruise. The plant is Pinocchio's ABA, integrated by
// RK4 at 4 kHz with the torque held over each 1 ms cycle. A computed-torque controller,
// shaped like a libfranka torque callback, tracks the reference motion; at the trigger
// the same callback plans the critical-joint stop with the robot model (ModelPass,
// Pinocchio at every instant of every pass) inside that one cycle and tracks it. As with
// libfranka, the callback returns the joint torque command without gravity, the robot
// adds g(q), and the limits are held in that interface (TorqueInterface::WithoutGravity):
// the joint torque within tau_max, the command's rate within dtau_max.
//
// Usage: example_03_control_loop PANDA_URDF
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "modalbrake/model_pass.hpp"
#include "modalbrake/modalbrake.hpp"
#include "modalbrake/pinocchio/pinocchio_model.hpp"

namespace {

using namespace modalbrake;
using Vec = Vector<Dynamic>;

constexpr double kCycle = 1e-3;        // control period [s]
constexpr int kSubsteps = 4;           // RK4 steps of the plant per cycle
constexpr double kKp = 400.0, kKd = 40.0;  // PD gains [1/s^2, 1/s], acceleration level (times M)
constexpr double kRest = 1e-3;         // rest: every |dq_j| below this [rad/s]
constexpr double kSettle = 0.2;        // simulated after the planned rest [s]

/// What the robot reports every cycle (libfranka's franka::RobotState, reduced).
struct RobotState {
  Vec q, dq;
};

/// The reference: from rest, a cosine acceleration to dq_cruise over t_acc, then cruise.
struct Motion {
  Vec q_start, dq_cruise;
  double t_start = 0.1, t_acc = 0.5;

  void sample(double t, Vec& q, Vec& dq, Vec& ddq) const {
    const double s = std::clamp(t - t_start, 0.0, 1e9);
    if (s < t_acc) {
      const double w = M_PI / t_acc;
      q = q_start + dq_cruise * (0.5 * (s - std::sin(w * s) / w));
      dq = dq_cruise * (0.5 * (1.0 - std::cos(w * s)));
      ddq = dq_cruise * (0.5 * w * std::sin(w * s));
    } else {
      q = q_start + dq_cruise * (0.5 * t_acc + (s - t_acc));
      dq = dq_cruise;
      ddq.setZero();
    }
  }
};

double median(std::vector<double> x) {
  std::nth_element(x.begin(), x.begin() + long(x.size() / 2), x.end());
  return x[x.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s PANDA_URDF\n", argv[0]);
    return 2;
  }
  // Joints 1, 2, 4 move; 3, 5, 6, 7 and the fingers are locked at the ready pose.
  pinocchio::ModelSpec spec;
  spec.moving_joints = {1, 2, 4};
  spec.locked_configuration = {0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4, 0.0, 0.0};
  spec.ee_frame = "panda_hand_tcp";
  pinocchio::LoadResult controller_model = pinocchio::PinocchioModel::from_urdf_file(argv[1], spec);
  pinocchio::LoadResult plant_model = pinocchio::PinocchioModel::from_urdf_file(argv[1], spec);
  if (!controller_model || !plant_model) {
    std::fprintf(stderr, "model: %s\n", (controller_model ? plant_model : controller_model).error.c_str());
    return 1;
  }
  pinocchio::PinocchioModel& model = *controller_model.model;
  pinocchio::PinocchioModel& plant = *plant_model.model;
  const Index n = model.dofs();

  JointLimits<Dynamic> limits(n);  // Franka FCI limits of joints 1, 2, 4
  limits.q_min << -2.8973, -1.7628, -3.0718;
  limits.q_max << 2.8973, 1.7628, -0.0698;
  limits.dq_max.setConstant(2.175);
  limits.ddq_max << 15.0, 7.5, 12.5;
  limits.dddq_max << 7500.0, 3750.0, 6250.0;
  limits.tau_max.setConstant(87.0);
  limits.tau_min = -limits.tau_max;
  limits.dtau_max.setConstant(1000.0);
  limits.torque_interface = TorqueInterface::WithoutGravity;  // libfranka's torque command

  // Everything the loop touches is allocated here, once.
  CriticalPlanner<Dynamic> planner(limits);
  ModelPass<Dynamic> pass(n);
  KnotPlan<Dynamic> stop(n);
  BrakeInput<Dynamic> trigger_state(n);
  BrakeSample<Dynamic> now(n), next(n);
  ModelState<Dynamic> at(n);
  Vec q_d(n), dq_d(n), ddq_d(n), dq_next(n), ddq_next(n), q_next(n), ddq_c(n), command(n), g(n), joint(n),
      tau_last(n), command_last(n), ddq_plant(n);

  Motion motion;
  motion.dq_cruise = 0.99 * limits.dq_max;
  const double t_trigger = motion.t_start + motion.t_acc + 0.15;  // the middle of a 0.3 s cruise
  // Centred so that the robot crosses the middle of each joint's range at the trigger.
  motion.q_start = 0.5 * (limits.q_min + limits.q_max) - motion.dq_cruise * (0.5 * motion.t_acc + 0.15);

  bool braking = false;
  InputError planned;
  double plan_time = 0.0, trigger_time = 0.0, rest_time = -1.0, worst_tau = 0.0, worst_dtau = 0.0;
  std::vector<double> cycle_times;
  cycle_times.reserve(4000);

  // The torque callback: called once per cycle with the measured state, returns the joint
  // torque command without gravity (the robot adds it).
  auto callback = [&](const RobotState& robot, double t) -> const Vec& {
    if (!braking && t >= t_trigger) {
      // Measured q, dq and the acceleration the held torque gives (the plant's, as the
      // study measures it); M, Mdot, n from the model.
      const auto start = std::chrono::steady_clock::now();
      (void)model.dynamics(robot.q, robot.dq, at);
      trigger_state.q = robot.q;
      trigger_state.dq = robot.dq;
      trigger_state.ddq = at.M.llt().solve(tau_last - at.n);
      trigger_state.M = at.M;
      trigger_state.Mdot = at.Mdot;
      trigger_state.n = at.n;
      planned = pass.plan(planner, trigger_state, model, stop);
      plan_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      braking = true;
      trigger_time = t;
    }
    if (braking && planned.ok()) {  // the stop's mean acceleration over the coming cycle
      stop.sample(t - trigger_time, now);
      stop.sample(t - trigger_time + kCycle, next);
      q_d = now.q;
      dq_d = now.dq;
      ddq_d = (next.dq - now.dq) / kCycle;
    } else {
      motion.sample(t, q_d, dq_d, ddq_d);
      motion.sample(t + kCycle, q_next, dq_next, ddq_next);
      ddq_d = (dq_next - dq_d) / kCycle;
    }
    (void)model.dynamics(robot.q, robot.dq, at);
    (void)model.gravity(robot.q, g);
    ddq_c = ddq_d + kKp * (q_d - robot.q) + kKd * (dq_d - robot.dq);
    command.noalias() = at.M * ddq_c;
    command += at.n - g;
    return command;
  };

  RobotState robot{Vec(n), Vec(n)};
  motion.sample(0.0, robot.q, robot.dq, ddq_d);
  tau_last.setZero();
  command_last.setZero();
  Vec k1q(n), k1v(n), k2q(n), k2v(n), k3q(n), k3v(n), k4q(n), k4v(n), qs(n), vs(n);
  for (int k = 0;; ++k) {
    const double t = k * kCycle;
    if (braking && (!planned.ok() || t - trigger_time > stop.duration + kSettle)) break;
    const auto start = std::chrono::steady_clock::now();
    const Vec& sent = callback(robot, t);
    cycle_times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    (void)plant.gravity(robot.q, joint);  // the robot adds gravity to the command
    joint += sent;
    const Vec applied = joint.cwiseMax(limits.tau_min).cwiseMin(limits.tau_max);
    if (braking && t > trigger_time) {
      for (Index j = 0; j < n; ++j) {
        worst_tau = std::max(worst_tau, std::abs(joint[j]) / limits.tau_max[j]);
        worst_dtau = std::max(worst_dtau, std::abs(sent[j] - command_last[j]) / kCycle / limits.dtau_max[j]);
      }
      if (rest_time < 0.0 && robot.dq.cwiseAbs().maxCoeff() < kRest) rest_time = t - trigger_time;
      if (robot.dq.cwiseAbs().maxCoeff() >= kRest) rest_time = -1.0;  // rest means staying at rest
    }
    tau_last = applied;
    command_last = sent;
    const double h = kCycle / kSubsteps;  // RK4 of the plant, torque held
    for (int s = 0; s < kSubsteps; ++s) {
      (void)plant.forward_dynamics(robot.q, robot.dq, applied, k1v);
      k1q = robot.dq;
      qs = robot.q + 0.5 * h * k1q; vs = robot.dq + 0.5 * h * k1v;
      (void)plant.forward_dynamics(qs, vs, applied, k2v);
      k2q = vs;
      qs = robot.q + 0.5 * h * k2q; vs = robot.dq + 0.5 * h * k2v;
      (void)plant.forward_dynamics(qs, vs, applied, k3v);
      k3q = vs;
      qs = robot.q + h * k3q; vs = robot.dq + h * k3v;
      (void)plant.forward_dynamics(qs, vs, applied, k4v);
      k4q = vs;
      robot.q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
      robot.dq += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
  }
  if (!planned.ok()) {
    std::printf("the stop was refused: %s\n", message(planned).c_str());
    return 1;
  }

  ModelState<Dynamic> planned_ee(n), reached_ee(n);
  (void)model.end_effector(stop.q_stop, planned_ee);
  (void)model.end_effector(robot.q, reached_ee);
  std::printf("setting s_2^cruise (Panda joints 1, 2, 4 at 99 %% of dq_max), 1 kHz, plant RK4 at %d kHz\n",
              kSubsteps);
  std::printf("critical-joint stop with the model: %s, %d planner calls, planned in %.1f us (inside the cycle: %s)\n",
              stop.critical ? "critical" : "direct fallback", pass.planner_calls(), 1e6 * plan_time,
              plan_time < kCycle ? "yes" : "no");
  std::printf("cycle compute time: median %.1f us, max %.1f us (the trigger cycle included)\n",
              1e6 * median(cycle_times), 1e6 * *std::max_element(cycle_times.begin(), cycle_times.end()));
  std::printf("rest after %.4f s (planned %.4f s, difference %+.1f ms)\n", rest_time, stop.duration,
              1e3 * (rest_time - stop.duration));
  std::printf("rest position error max |q - q_stop| = %.2e rad, end effector %.2e m from the prediction\n",
              (robot.q - stop.q_stop).cwiseAbs().maxCoeff(), (reached_ee.ee_position - planned_ee.ee_position).norm());
  std::printf("largest |tau_J| / tau_max = %.4f, largest rate of the command (without gravity) / dtau_max = %.4f "
              "(1 ms differences)\n",
              worst_tau, worst_dtau);
  // The example fails where the robot does not come to rest where and when planned.
  const bool ok = rest_time > 0.0 && std::abs(rest_time - stop.duration) < 0.02 &&
                  (robot.q - stop.q_stop).cwiseAbs().maxCoeff() < 1e-2;
  return ok ? 0 : 1;
}
