"""Elastic and dissipative elements as potentials and generalized forces.

Every elastic element contributes a potential ``U_e(q, ...)``; its generalized force is
``-dU_e/dq`` and the stiffness matrix is the Hessian ``K(q) = d2U_e/dq2`` (eigenmodes
paper, eq. 2 and footnote 2). Dissipative elements contribute generalized forces.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca


def linear_spring(k, deflection) -> ca.SX:
    """``k d^2 / 2``."""
    return 0.5 * k * deflection**2


def polynomial_spring(coefficients: Sequence, deflection) -> ca.SX:
    """Odd-force polynomial spring ``sum_i c_i d^(2i+2) / (2i+2)``: coefficients
    ``(k_lin, k_cub, ...)`` give the force ``k_lin d + k_cub d^3 + ...`` (the pantograph
    leg potential of the eigenmodes paper, section IV-B, is ``(k_lin, k_cub)``)."""
    return sum(c * deflection ** (2 * i + 2) / (2 * i + 2) for i, c in enumerate(coefficients))


def series_elastic_potential(k, motor_position, joint_position) -> ca.SX:
    """Spring of a series-elastic actuator, ``k (theta - q)^2 / 2``; ``theta`` is the
    motor position (an input, or a state when the motor inertia is modelled)."""
    return 0.5 * k * (motor_position - joint_position) ** 2


def virtual_spring(k, task_value, rest_value) -> ca.SX:
    """A spring acting on a task coordinate ``x = f(q)``, ``k (f(q) - f0)^2 / 2`` (the polar
    leg springs of the trotting/pronking paper, eq. 10)."""
    return 0.5 * k * (task_value - rest_value) ** 2


def viscous_damping(d, velocity) -> ca.SX:
    """Generalized force ``-d v`` (``d`` scalar or a matching column)."""
    return -d * velocity


def stiffness_matrix(potential, q: ca.SX) -> ca.SX:
    """``K(q) = d2U/dq2``."""
    return ca.hessian(potential, q)[0]


def motor_pd_dynamics(B, k_p, k_d, theta, thetad, theta_des, spring_torque) -> ca.SX:
    """Motor acceleration of a series-elastic actuator with rotor inertia ``B`` driven by
    a PD position loop, ``B thetadd = k_p (theta_des - theta) - k_d thetad - tau_s``
    (modal matching paper, section III-B, with ``tau_s = k (theta - q)`` the spring
    torque)."""
    return (k_p * (theta_des - theta) - k_d * thetad - spring_torque) / B
