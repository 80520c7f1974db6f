"""Example 1 (Python): modal decomposition and modal limits of the paper's Panda."""

import numpy as np

import modalbrake as mb

robot = mb.Robot.panda(moving_joints=[1, 2, 4])  # Franka limits, joints 3, 5, 6, 7 locked
q = robot.neutral()                                # the ready pose
dq = 0.5 * robot.limits.dq_max                     # 50 % of the velocity limit [rad/s]

M = robot.mass_matrix(q)
Q, m = mb.modal_decomposition(M)
print("modal masses m [kg m^2]:", np.round(m, 4))

for method in mb.MODAL_METHODS:
    lim = mb.modal_limits(M, robot.limits, method, Mdot=robot.mass_matrix_dot(q, dq), dq=dq,
                          n=robot.nonlinear_effects(q, dq))
    print(f"{method:>12}: ddq_Q in [{np.round(lim.ddq_min, 3)}, {np.round(lim.ddq_max, 3)}] rad/s^2")

try:
    mb.modal_limits(M, robot.limits.scaled(ddq_max=0.0), "optimized")
except mb.InvalidInputError as error:
    print("refused:", error)
