"""``drake-toppra``: Drake's TOPP-RA (``pydrake.multibody.optimization.Toppra``) as a Drake user runs it.

The robot is a ``MultibodyPlant`` parsed from the URDF of the benchmark's own Pinocchio model
(:func:`toppbench.robots.peer_model.urdf_text`: one route for catalog, reduced and in-code
robots; Drake's mass matrix, bias and gravity then equal Pinocchio's RNEA to round-off,
tests/test_methods/test_drake_toppra.py). The path is a ``PiecewisePolynomial.CubicHermite`` from
the path's values and slopes at its knots: the benchmark's paths are cubic between knots, so it
is the same path (checked at every gridpoint, to 1e-9, before solving). The grid is toppra's,
N + 1 uniform gridpoints; ``AddJointTorqueLimit``, ``AddJointVelocityLimit`` and
``AddJointAccelerationLimit`` (the last two where the robot has those limits), with the
discretization an option like toppra's (``interpolation`` by default); ``SolvePathParameterization``
(CLP inside) gives s(t).

What Drake models, and what it does not (``unsupported``, never approximated):

* reflected rotor inertia: the armature goes in as each joint's actuator ``drake:rotor_inertia``
  (gear ratio 1); Drake's ``AddJointTorqueLimit`` reads ``CalcMassMatrix``, which includes it;
* viscous friction: Drake's torque limit is M(q) v̇ + C(q, v) − g(q) — joint damping is a force
  element it leaves out, and p(s) ṡ is not linear in (s̈, ṡ²);
* Coulomb friction: a MultibodyPlant has no joint Coulomb friction for it to read;
* boundary path speeds other than rest: ``SolvePathParameterization`` fixes ṡ = 0 at both ends.

The profile is Drake's own: the gridpoints and ṡ at each (the constant term and slope of each
segment of s(t); ṡ = 0 at the end, as Drake imposes). ``Solution.delivered`` is what a Drake user
runs: the path trajectory composed with Drake's s(t).
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from toppbench.methods.base import MethodOptions, Option, OptionKind, register
from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.solution import PhaseProfile, Solution, Status
from toppbench.robots.peer_model import path_knots, urdf_text
from toppbench.robots.problem import PathProblem

DISCRETIZATIONS = ("interpolation", "collocation")
PATH_MATCH = 1e-9
"""Largest |q − q_Drake| (and of q', q'') at a gridpoint, relative to the path's size, for Drake's
Hermite path to count as the benchmark's path."""
INSTALL_HINT = "pip install 'toppbench[peers]' (or pip install drake)"


def drake_missing() -> str:
    """Why pydrake cannot be used here ("" when it can)."""
    try:
        import pydrake.multibody.optimization  # noqa: F401  (heavy; imported when the method runs)
    except ImportError as error:
        return f"pydrake is not importable ({error}); {INSTALL_HINT}"
    return ""


def _optimization() -> Any:
    """``pydrake.multibody.optimization``, as Any: its stubs type array arguments as no real array can be."""
    import pydrake.multibody.optimization

    return pydrake.multibody.optimization


def unsupported_reason(problem: PathProblem) -> str:
    """Why Drake's Toppra cannot solve ``problem`` exactly ("" when it can)."""
    robot = problem.robot
    if problem.robot.continuous_joints.any():
        return ("continuous joints: the model handed to the peer library is written with one-DOF joints only "
                "(robots/peer_model.py), and Pinocchio stores a continuous joint as (cos, sin)")
    if robot.has_viscous_friction:
        return ("viscous friction: Drake's Toppra torque limit is M(q)v̇ + C(q, v) − g(q) (joint damping, a force "
                "element, is left out) and p(s)·ṡ is not linear in (s̈, ṡ²)")
    if robot.has_coulomb_friction:
        return "Coulomb friction: a Drake MultibodyPlant has no joint Coulomb friction for its Toppra to read"
    if problem.start_path_speed != 0.0 or problem.end_path_speed != 0.0:
        return "boundary path speeds: Drake's SolvePathParameterization starts and ends at rest (ṡ = 0)"
    if path_knots(problem.path) is None:
        return "the path has no knots between which it is a cubic (Drake needs it as a PiecewisePolynomial)"
    return ""


def drake_plant(problem: PathProblem):
    """A finalized MultibodyPlant of the problem's robot (armature as rotor inertia) and Pinocchio's gravity."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    model = problem.robot.model
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(urdf_text(model, "toppbench_robot"), "urdf")
    plant.Finalize()
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(model.gravity.linear, dtype=float))
    return plant


def drake_path(problem: PathProblem, s: np.ndarray):
    """The path as Drake's CubicHermite trajectory in s, and its largest relative mismatch at ``s``."""
    from pydrake.trajectories import PiecewisePolynomial

    path = problem.path
    knots = path_knots(path)
    assert knots is not None  # unsupported_reason() turned such a path away
    trajectory = PiecewisePolynomial.CubicHermite(knots, path.q(knots).T, path.dq_ds(knots).T)
    mismatch = 0.0
    for order, ours in enumerate((path.q(s), path.dq_ds(s), path.d2q_ds2(s))):
        theirs = (trajectory if order == 0 else trajectory.MakeDerivative(order)).vector_values(s).T
        mismatch = max(mismatch, float(np.max(np.abs(theirs - ours))) / max(float(np.max(np.abs(ours))), 1.0))
    return trajectory, mismatch


class _LogCapture(logging.Handler):
    """The messages Drake logs during a solve (its Toppra says there why it found no parameterization)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _delivered(path_trajectory, parameterization) -> DeliveredTrajectory:
    """q(t) = path(s(t)) with Drake's own s(t) and path trajectory, as a Drake user evaluates it."""

    def build():
        s_of_t = parameterization
        sd_of_t, sdd_of_t = s_of_t.MakeDerivative(1), s_of_t.MakeDerivative(2)
        tangent, curvature = path_trajectory.MakeDerivative(1), path_trajectory.MakeDerivative(2)

        def sample(times: np.ndarray):
            s = s_of_t.vector_values(times)[0]
            sd, sdd = sd_of_t.vector_values(times)[0], sdd_of_t.vector_values(times)[0]
            q = path_trajectory.vector_values(s).T
            dq_ds, d2q_ds2 = tangent.vector_values(s).T, curvature.vector_values(s).T
            return q, dq_ds * sd[:, None], dq_ds * sdd[:, None] + d2q_ds2 * (sd**2)[:, None]

        return s_of_t.end_time() - s_of_t.start_time(), sample

    return DeliveredTrajectory("Drake Toppra s(t) with the path trajectory", build)


@register("drake-toppra")
class DrakeToppraMethod:
    """Drake's ``Toppra`` on toppra's grid with every joint limit the robot has.

    Options: ``grid`` (intervals, default 100); ``extra["discretization"]``
    (``"interpolation"`` default, or ``"collocation"``).
    """

    name = "drake-toppra"
    uses_grid = True
    option_schema = (Option("discretization", OptionKind.CHOICE, "interpolation", "Drake Toppra's discretization",
                            choices=DISCRETIZATIONS),)

    def solve(self, problem: PathProblem, options: MethodOptions) -> Solution:
        reason = drake_missing() or unsupported_reason(problem)
        if reason:
            return Solution(Status.UNSUPPORTED, f"drake-toppra: {reason}")
        optimization = _optimization()
        Toppra, ToppraDiscretization = optimization.Toppra, optimization.ToppraDiscretization
        scheme_name = options.get("discretization", "interpolation")
        scheme = (ToppraDiscretization.kInterpolation if scheme_name == "interpolation"
                  else ToppraDiscretization.kCollocation)
        s = np.linspace(0.0, 1.0, (100 if options.grid is None else int(options.grid)) + 1)
        robot = problem.robot
        start = time.process_time()
        path_trajectory, mismatch = drake_path(problem, s)
        if mismatch > PATH_MATCH:
            return Solution(Status.UNSUPPORTED, f"drake-toppra: the path is not cubic between its knots (Drake's "
                            f"Hermite path is {mismatch:.3g} away at a gridpoint)", setup_s=time.process_time() - start)
        plant = drake_plant(problem)
        toppra = Toppra(path_trajectory, plant, s)
        limit = problem.torque_limit
        toppra.AddJointTorqueLimit(-limit, limit, scheme)
        if robot.velocity_limit is not None:
            toppra.AddJointVelocityLimit(-robot.velocity_limit, robot.velocity_limit)
        if robot.acceleration_limit is not None:
            toppra.AddJointAccelerationLimit(-robot.acceleration_limit, robot.acceleration_limit, scheme)
        setup_s = time.process_time() - start
        capture = _LogCapture()
        logger = logging.getLogger("drake")
        logger.addHandler(capture)
        try:
            start = time.process_time()
            result = toppra.SolvePathParameterization()
            solve_s = time.process_time() - start
        finally:
            logger.removeHandler(capture)
        details: dict[str, Any] = {"discretization": scheme_name, "path_mismatch": mismatch}
        if result is None:
            said = "; ".join(capture.messages) or "no parameterization"
            status = Status.INFEASIBLE if "controllable" in said else Status.FAILED
            return Solution(status, f"drake-toppra: {said}", setup_s=setup_s, solve_s=solve_s, details=details)
        times = np.asarray(result.get_segment_times(), dtype=float)
        # Each segment's s(t) = s_k + ṡ_k τ + u_k τ²/2: ṡ at a gridpoint is its segment's slope at τ = 0.
        sd = np.append(result.MakeDerivative(1).vector_values(times[:-1])[0], problem.end_path_speed)
        profile = PhaseProfile(s, np.maximum(sd, 0.0))
        return Solution(Status.OK, "", profile, setup_s, solve_s, details, _delivered(path_trajectory, result))
