"""``toppra-cpp``: the C++ toppra library (``cmeel-toppra``) through toppbench's own binding.

The binding (``methods/toppra_cpp/binding/``, module ``toppbench_toppra_cpp``) is an optional
part: ``make install`` builds it where a C++ compiler and CMake are; ``pip install toppbench``
alone does not, and the method then answers ``unsupported``, naming why.

Same configuration as ``toppra``: TOPP-RA with the Seidel solver on the caller's N + 1 uniform
gridpoints, toppra's own joint-torque constraint with Coulomb friction as its friction
coefficients, joint velocity and acceleration constraints where the robot has those limits,
the interpolation discretization by default (an option, as for ``toppra``). The torque
constraint is C++ toppra's ``jointTorque::Pinocchio`` — RNEA in C++ on a Pinocchio model the
binding builds from the robot's own joint chain (:func:`toppbench.robots.peer_model.joint_chain`,
armature included) — rather than its generic ``JointTorque`` with RNEA called back into Python:
a Python call per gridpoint and evaluation would time the interpreter, not the library. The
path is C++ toppra's ``PiecewisePolyPath::CubicHermiteSpline`` through the path's knots (the
benchmark's paths are cubic between knots: the same path).

What it does not do (``unsupported``, never approximated): viscous friction (p(s)·ṡ is not linear
in (s̈, ṡ²), as for ``toppra``). Unlike the Python ``toppra`` method it does not rescale the path:
C++ toppra bounds ṡ² by 100 in its controllable sets, and a profile on that bound is reported
``failed`` with the bound named, never as an optimum.

``Solution.delivered`` is C++ toppra's ``parametrizer::ConstAccel`` on the solved profile, what a
C++ toppra user evaluates.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.peer_model import JointKind, joint_chain, path_knots
from toppbench.robots.problem import PathProblem

DISCRETIZATIONS = ("interpolation", "collocation")
SPEED_SQUARED_BOUND = 100.0
"""The bound C++ toppra puts on ṡ² when it computes the controllable sets (algorithm.cpp)."""
ON_BOUND = 1.0 - 1e-6
BUILD_HINT = "build it with `make install` (needs a C++ compiler and CMake)"
RETURN_CODES = {0: Status.OK, 2: Status.INFEASIBLE, 3: Status.FAILED}
"""C++ toppra's ReturnCode: OK, ERR_FAIL_CONTROLLABLE, ERR_FAIL_FORWARD_PASS (others: error)."""


def binding_missing() -> str:
    """Why the binding cannot be used here ("" when it can)."""
    try:
        import toppbench_toppra_cpp  # noqa: F401  (the optional compiled part)
    except ImportError as error:
        return f"the C++ toppra binding toppbench_toppra_cpp is not importable ({error}); {BUILD_HINT}"
    return ""


def unsupported_reason(problem: PathProblem) -> str:
    """Why C++ toppra cannot solve ``problem`` exactly ("" when it can)."""
    if problem.robot.continuous_joints.any():
        return ("continuous joints: the model handed to the peer library is written with one-DOF joints only "
                "(robots/peer_model.py), and Pinocchio stores a continuous joint as (cos, sin)")
    if problem.robot.has_viscous_friction:
        return ("viscous friction p(s)·ṡ is not linear in (s̈, ṡ²): C++ toppra's joint-torque constraint cannot "
                "model it (as for toppra)")
    if path_knots(problem.path) is None:
        return "the path has no knots between which it is a cubic (C++ toppra needs it as a PiecewisePolyPath)"
    return ""


def binding_problem(problem: PathProblem, s: np.ndarray, interpolation: bool):
    """The binding's ``Problem`` for ``problem`` on gridpoints ``s`` (robot, path, constraints built in C++)."""
    from toppbench_toppra_cpp import Problem

    robot, path = problem.robot, problem.path
    chain = joint_chain(robot.model)
    knots = path_knots(path)
    assert knots is not None  # unsupported_reason() turned such a path away
    empty = np.zeros(0)
    return Problem(
        names=[joint.name for joint in chain],
        parents=[joint.parent for joint in chain],
        kinds=[0 if joint.kind is JointKind.REVOLUTE else 1 for joint in chain],
        axes=np.array([joint.axis for joint in chain]),
        rotations=np.array([joint.rotation.ravel() for joint in chain]),
        translations=np.array([joint.translation for joint in chain]),
        masses=np.array([joint.mass for joint in chain]),
        centers=np.array([joint.center_of_mass for joint in chain]),
        inertias=np.array([joint.rotational_inertia.ravel() for joint in chain]),
        armature=np.array([joint.armature for joint in chain]),
        gravity=np.asarray(robot.model.gravity.linear, dtype=float),
        torque_limit=np.asarray(problem.torque_limit, dtype=float),
        coulomb_friction=np.asarray(robot.coulomb_friction, dtype=float),
        velocity_limit=empty if robot.velocity_limit is None else np.asarray(robot.velocity_limit, dtype=float),
        acceleration_limit=(empty if robot.acceleration_limit is None
                            else np.asarray(robot.acceleration_limit, dtype=float)),
        knots=knots, positions=path.q(knots), slopes=path.dq_ds(knots), gridpoints=s, interpolation=interpolation,
    )


def _delivered(instance) -> DeliveredTrajectory:
    """C++ toppra's ConstAccel parametrizer on the solved profile (built on first use)."""

    def build():
        duration = instance.make_trajectory()

        def sample(times: np.ndarray):
            times = np.ascontiguousarray(times, dtype=float)
            return tuple(instance.evaluate(times, order) for order in range(3))

        return duration, sample

    return DeliveredTrajectory("C++ toppra parametrizer::ConstAccel", build)


@register("toppra-cpp")
class ToppraCppMethod:
    """C++ toppra (TOPP-RA, Seidel, ``jointTorque::Pinocchio``) on toppra's grid.

    Options: ``grid`` (intervals, default 100); ``extra["discretization"]``
    (``"interpolation"`` default, or ``"collocation"``).
    """

    name = "toppra-cpp"
    uses_grid = True
    option_schema = (Option("discretization", OptionKind.CHOICE, "interpolation", "C++ toppra's discretization",
                            choices=DISCRETIZATIONS),)

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        reason = binding_missing() or unsupported_reason(problem)
        if reason:
            return Solution(Status.UNSUPPORTED, f"toppra-cpp: {reason}")
        scheme = options.get("discretization", "interpolation")
        s = np.linspace(0.0, 1.0, (100 if options.grid is None else int(options.grid)) + 1)
        start = time.process_time()
        instance = binding_problem(problem, s, scheme == "interpolation")
        setup_s = time.process_time() - start
        start = time.process_time()
        code, error = instance.solve(problem.start_path_speed, problem.end_path_speed)
        solve_s = time.process_time() - start
        details: dict[str, Any] = {"discretization": scheme, "return_code": int(code)}
        status = RETURN_CODES.get(int(code), Status.ERROR)
        if status is not Status.OK:
            message = f"toppra-cpp: C++ toppra return code {code}" + (f" ({error.strip()})" if error.strip() else "")
            return Solution(status, message, setup_s=setup_s, solve_s=solve_s, details=details)
        x = np.asarray(instance.path_speed_squared(), dtype=float)
        if not np.all(np.isfinite(x)):
            return Solution(Status.FAILED, "toppra-cpp: C++ toppra returned a non-finite ṡ²", setup_s=setup_s,
                            solve_s=solve_s, details=details)
        profile = PhaseProfile(s, np.sqrt(np.maximum(x, 0.0)))
        if np.max(x) >= SPEED_SQUARED_BOUND * ON_BOUND:
            where = s[x >= SPEED_SQUARED_BOUND * ON_BOUND]
            message = (f"toppra-cpp: C++ toppra's bound ṡ² <= {SPEED_SQUARED_BOUND:g} binds for s in "
                       f"[{where.min():.4g}, {where.max():.4g}]: the duration is floored by the solver's bound, "
                       "not the robot's limits")
            return Solution(Status.FAILED, message, profile, setup_s, solve_s, details)
        return Solution(Status.OK, "", profile, setup_s, solve_s, details, _delivered(instance))
