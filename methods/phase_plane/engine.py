"""The engine a switching method runs on, chosen from its options, and the presolve on its table."""

from __future__ import annotations

from toppbench.methods.base import Option, OptionKind
from toppbench.methods.phase_plane.feasibility import Feasibility, check_feasibility
from toppbench.methods.phase_plane.integrator import CompiledIntegrator, IntegrationSettings
from toppbench.methods.phase_plane.oracle import PhaseIntegrator
from toppbench.robots.problem import PathProblem


def choose_integrator(problem: PathProblem, engine: str = "compiled", rtol: float | None = None,
                      atol: float | None = None) -> tuple[PhaseIntegrator | CompiledIntegrator, bool]:
    """The integrator a switching method runs on, and whether it is the SciPy oracle.

    The compiled engine is the method; the SciPy one (``engine = "numpy"``) is its test oracle,
    also used where the path has no table (not piecewise smooth: it evaluates exactly). The
    compiled engine's steps are bounded by two controls: its Dormand–Prince tolerances (1e-10,
    1e-11: the knots' b and t, to well under the 1e-9 its durations are compared at) and the
    profile's own error between the knots (``IntegrationSettings.profile_tolerance``, estimated
    at each step's middle), which is what the verifier measures.
    """
    oracle = engine == "numpy"
    default_rtol, default_atol = (1e-11, 1e-12) if oracle else (1e-10, 1e-11)
    settings = IntegrationSettings(rtol=default_rtol if rtol is None else rtol,
                                   atol=default_atol if atol is None else atol)
    try:
        return (PhaseIntegrator(problem, settings) if oracle else CompiledIntegrator(problem, settings)), oracle
    except ValueError:  # no table for this path
        return PhaseIntegrator(problem, IntegrationSettings()), True


ENGINE_OPTIONS = (
    Option("engine", OptionKind.CHOICE, "compiled", "the integrator: compiled, or numpy (the SciPy test oracle)",
           choices=("compiled", "numpy")),
    Option("rtol", OptionKind.NUMBER, None, "Dormand–Prince relative tolerance (1e-10; 1e-11 for the oracle)",
           maximum=1e-2, above=0.0),
    Option("atol", OptionKind.NUMBER, None, "Dormand–Prince absolute tolerance (1e-11; 1e-12 for the oracle)",
           maximum=1e-2, above=0.0),
    Option("profile_tolerance", OptionKind.NUMBER, 1e-7, "the oracle's constant-s̈ profile: relative torque error "
           "allowed between its knots", maximum=0.1, above=0.0),
    Option("max_profile_knots", OptionKind.INTEGER, 1_000_000, "the oracle's constant-s̈ profile: most knots",
           minimum=16, maximum=10_000_000),
)
"""The options of the switching methods' engine (:func:`engine_for`) and profile assembly."""


def engine_for(problem: PathProblem, options) -> tuple[PhaseIntegrator | CompiledIntegrator, bool, Feasibility]:
    """:func:`choose_integrator` from a method's options (``engine``, ``rtol``, ``atol``), and
    the feasibility presolve on the engine's own table: one batch of Pinocchio calls for both."""


    integrator, oracle = choose_integrator(problem, options.get("engine", "compiled"), options.get("rtol", None),
                                           options.get("atol", None))
    table = integrator.table if isinstance(integrator, CompiledIntegrator) else None  # not oracle
    return integrator, oracle, check_feasibility(problem, table=table)
