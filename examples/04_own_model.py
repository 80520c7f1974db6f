"""Example 4 (Python): the critical stop held under model values of your own.

robot.plan(planner, state) evaluates Pinocchio along the stop and plans again until the
plan settles. Where the dynamics come from elsewhere (the vendor's model, an identified
one), give the planner those values at instants of the stop instead: mb.StopModel.
"""

import numpy as np

import modalbrake as mb
from modalbrake.plan_torques import plan_torques

robot = mb.Robot.panda()  # all seven joints; here it only stands in for "your model"
planner = mb.BrakePlanner(robot.limits, method="critical")
state = robot.state(robot.neutral(), dq=0.6 * robot.limits.dq_max)

frozen = planner.plan(state)  # M, Mdot and n frozen at the trigger


# Your model at instants of that plan: a third in, two thirds in, and at rest.
instants = []
for t in (frozen.duration / 3, 2 * frozen.duration / 3, frozen.duration):
    s = frozen.sample(t)
    shift, slope = robot.rate_of_n(s.q, s.dq)  # the rate of n its torque interface rates
    instants.append(mb.ModelInstant(robot.mass_matrix(s.q), t=t, Mdot=robot.mass_matrix_dot(s.q, s.dq),
                                    n=robot.nonlinear_effects(s.q, s.dq), dtau_shift=shift, dn_dv=slope))
shift, slope = robot.rate_of_n(state.q, state.dq)
reserve = 1e-3 * robot.limits.dtau_max  # torque rate kept free for what the instants do not see
own = planner.plan(state, mb.StopModel(instants, dtau_reserve=reserve, dtau_shift=shift, dn_dv=slope))
settled = robot.plan(planner, state)  # the same, with Pinocchio's passes


def rate_ratio(plan: mb.BrakePlan) -> float:
    """The largest |torque rate| / dtau_max of a plan on the robot's model, 5 kHz grid."""
    rate = plan_torques(robot, plan, np.arange(0.0, plan.duration, 2e-4)).rate
    return float(np.max(np.abs(rate) / robot.limits.dtau_max))


for name, plan in (("frozen at the trigger", frozen), ("your three instants", own),
                   ("robot.plan", settled)):
    print(f"{name:>22}: stops in {plan.duration:.4f} s, torque rate up to {rate_ratio(plan):.3f} of its limit")
