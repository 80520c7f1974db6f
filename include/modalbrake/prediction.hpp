#pragma once
/// End-effector stopping distance of a plan inside the control cycle (paper Sec. 3.6):
/// the caller supplies the forward kinematics (libfranka's franka::Model, Pinocchio, an
/// analytic FK), so the core stays free of any robot model.
#include <Eigen/Core>

#include "modalbrake/brake_io.hpp"

namespace modalbrake {

struct StoppingDistance {
  double time = 0.0;          ///< stopping time [s] (= plan.duration)
  double path_length = 0.0;   ///< end-effector path length, sum of chords [m] (-> arc length from below)
  double displacement = 0.0;  ///< |p(rest) - p(trigger)| [m]
};

/// Samples `plan` at `segments + 1` evenly spaced instants and maps each through
/// `fk(q, p)`, which writes the end-effector position `p` (Eigen::Vector3d&) for joint
/// positions `q` [rad]. Real-time safe if `fk` is; `work` must be sized for the plan.
/// The chord sum converges quadratically in 1/segments (about 1e-5 relative at 50).
/// Works for any plan class (BrakePlan, DirectPlan).
template <int N, template <int> class Plan, class ForwardKinematics>
[[nodiscard]] StoppingDistance predict_stopping_distance(const Plan<N>& plan, ForwardKinematics&& fk,
                                                         int segments, BrakeSample<N>& work) noexcept {
  StoppingDistance out;
  out.time = plan.duration;
  Eigen::Vector3d start, previous, current;
  fk(plan.q0, start);
  previous = start;
  current = start;
  const int count = segments > 0 ? segments : 1;
  for (int k = 1; k <= count && plan.duration > 0.0; ++k) {
    plan.sample(plan.duration * double(k) / double(count), work);
    fk(work.q, current);
    out.path_length += (current - previous).norm();
    previous = current;
  }
  out.displacement = (current - start).norm();
  return out;
}

}  // namespace modalbrake
