"""Independent references for the tests.

Nothing here uses the methods' code or the path-projected coefficients: the bounds on s̈ come
from ``Robot.inverse_dynamics`` on the joint trajectory, which is affine in s̈ at fixed (s, ṡ).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from toppbench.robots.problem import PathProblem


def acceleration_bounds(problem: PathProblem, s: float, sd: float) -> tuple[float, float]:
    """[lower, upper] of admissible s̈ at (s, ṡ), from two inverse-dynamics calls."""
    path = problem.path
    q, tangent, curvature = path.q([s])[0], path.dq_ds([s])[0], path.d2q_ds2([s])[0]
    direction = np.sign(tangent)
    def torque(sdd: float) -> np.ndarray:
        return problem.robot.inverse_dynamics(q, tangent * sd, tangent * sdd + curvature * sd**2, direction)
    base = torque(0.0)
    slope = torque(1.0) - base
    limit = problem.torque_limit
    lower, upper = -np.inf, np.inf
    for j in range(problem.dof):
        if abs(slope[j]) < 1e-12:
            continue
        a, b = sorted(((limit[j] - base[j]) / slope[j], (-limit[j] - base[j]) / slope[j]))
        lower, upper = max(lower, a), min(upper, b)
    return lower, upper


def phase_plane_reference(problem: PathProblem, rtol: float = 1e-12, atol: float = 1e-13) -> float:
    """Minimum traversal time for a problem whose optimum has no MVC contact.

    Forward branch: s̈ = upper bound from (0, ṡ_start) to s = 1; backward branch: s̈ = lower
    bound from (1, ṡ_end) back to s = 0; both in time with DOP853. The optimum switches where
    they cross.
    """
    def forward(t, y):
        return [y[1], acceleration_bounds(problem, min(max(y[0], 0.0), 1.0), y[1])[1]]

    def backward(t, y):
        return [-y[1], -acceleration_bounds(problem, min(max(y[0], 0.0), 1.0), y[1])[0]]

    def reached(target):
        def event(t, y):
            return y[0] - target
        event.terminal = True
        return event

    fwd = solve_ivp(forward, (0, 100), [0.0, problem.start_path_speed], "DOP853", rtol=rtol, atol=atol,
                    events=reached(1.0), dense_output=True)
    bwd = solve_ivp(backward, (0, 100), [1.0, problem.end_path_speed], "DOP853", rtol=rtol, atol=atol,
                    events=reached(0.0), dense_output=True)
    t_f, t_b = fwd.t[-1], bwd.t[-1]

    def backward_time_at(s: float) -> float:
        f = lambda tau: bwd.sol(tau)[0] - s  # noqa: E731
        if f(0.0) <= 0.0:
            return 0.0
        if f(t_b) >= 0.0:
            return t_b
        return brentq(f, 0.0, t_b, xtol=1e-15, rtol=1e-15)

    def gap(t: float) -> float:
        s, sd = fwd.sol(t)
        return sd - bwd.sol(backward_time_at(min(max(s, 0.0), 1.0)))[1]

    t_star = brentq(gap, 0.0, t_f, xtol=1e-15, rtol=1e-15)
    return float(t_star + backward_time_at(fwd.sol(t_star)[0]))


def gantry_model(mass_vertical: float, mass_horizontal: float, limits: tuple[float, float]) -> pin.Model:
    """Two prismatic joints: a vertical axis (z, under gravity) carrying a horizontal one (x)."""
    model = pin.Model()
    lift = model.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "lift",
                          max_effort=np.array([limits[0]]), max_velocity=np.array([10.0]),
                          min_config=np.array([-2.0]), max_config=np.array([2.0]))
    model.appendBodyToJoint(lift, pin.Inertia(mass_vertical, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    slide = model.addJoint(lift, pin.JointModelPX(), pin.SE3.Identity(), "slide",
                           max_effort=np.array([limits[1]]), max_velocity=np.array([10.0]),
                           min_config=np.array([-2.0]), max_config=np.array([2.0]))
    model.appendBodyToJoint(slide, pin.Inertia(mass_horizontal, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    return model
