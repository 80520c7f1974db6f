"""Example 2 (Python): plan a stop at the trigger and predict it before braking."""

import numpy as np

import modalbrake as mb

robot = mb.Robot.panda(moving_joints=[1, 2, 4])
planner = mb.BrakePlanner(robot.limits, method="conservative")   # construct once

state = robot.state(robot.neutral(), dq=0.5 * robot.limits.dq_max)  # M, Mdot, n filled in
plan = planner.plan(state)
prediction = robot.predict(plan, dt=1e-3)

print(plan)
print("stopping angles [rad]:", np.round(plan.stopping_angles, 4))
print(f"end effector: path {prediction.path_length:.4f} m, displacement {prediction.displacement:.4f} m")

# In the control loop: command tau_J = M(q) ddq_b(t) + n(q, dq) every cycle until rest.
for t in (0.0, 0.5 * plan.duration, plan.duration):
    s = plan.sample(t)
    print(f"t = {t:.4f} s: dq = {np.round(s.dq, 4)}, tau~ = {np.round(s.tau, 3)} Nm")

# The near-time-optimal direct stop, planned with the model's M along the stop so that the
# real robot keeps the torque-rate limit too.
direct = mb.BrakePlanner(robot.limits, method="direct")
fast = robot.plan(direct, state)
print(fast, f"({plan.duration / fast.duration:.2f}x faster than {plan.method})")
