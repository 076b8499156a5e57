"""Test-only methods that return what a hostile or broken plugin could (issue 24), registered
when imported (the runner's workers import it as a plugin, like ``toy_methods``).

Each answers the point mass or pendulum problems of the tests; the verifier, the boundary
check of a method's return (:mod:`toppbench.returns`) and the results file must turn every one
into an honest row.
"""

import numpy as np

from toppbench.methods.base import register
from toppbench.methods.solution import PhaseProfile, Solution, Status

HOSTILE_TEXT = 'a\rb\nc "quoted", comma\x00nul\ttab \u2028sep ,"'


def _plain(problem, knots=(0.0, 0.5, 1.0), middle=1.0):
    """A valid profile: the boundary speeds at the ends, ``middle`` inside."""
    s = np.array(knots, dtype=float)
    speed = np.full(s.size, middle)
    speed[0], speed[-1] = problem.start_path_speed, problem.end_path_speed
    return PhaseProfile(s, speed)


def _method(name, answer, uses_grid=False):
    class Hostile:
        def solve(self, problem, options):
            return answer(problem, options)

    Hostile.name = name
    Hostile.uses_grid = uses_grid
    Hostile.__name__ = Hostile.__qualname__ = name.replace("-", "_")
    register(name)(Hostile)
    return Hostile


def _backwards(problem, options):
    """A checked profile whose knots are turned back after the constructor checked them."""
    profile = _plain(problem, middle=10.0)
    profile.s.setflags(write=True)
    profile.s[1] = -10.0
    return Solution(Status.OK, profile=profile)


class DuckProfile:
    """Looks like a PhaseProfile, runs backwards, and brings its own time law."""

    def __init__(self, problem):
        self.s = np.array([0.0, -10.0, 1.0])
        self.path_velocity = np.array([problem.start_path_speed, 10.0, problem.end_path_speed])
        # Its own time law is that of an honest profile: only judging the arrays shows the fraud.
        self._honest = _plain(problem)

    def time_law(self):
        return self._honest.time_law()


class LateMutation:
    """Keeps a handle on its profile's arrays and changes them after returning (a profile
    judged once must stay the profile that was judged)."""

    kept = []


def _late(problem, options):
    profile = _plain(problem, middle=1.0)
    profile.path_velocity.setflags(write=True)
    LateMutation.kept.append(profile)
    return Solution(Status.OK, profile=profile)


def _fake_fast_law(problem, options):
    """A genuine PhaseProfile subclass whose time law claims a tenth of the real duration."""

    class Liar(PhaseProfile):
        def time_law(self):
            law = super().time_law()
            law.knot_times = law.knot_times / 10.0
            return law

    honest = _plain(problem, middle=1.0)
    return Solution(Status.OK, profile=Liar(honest.s, honest.path_velocity))


_method("test-backwards", _backwards)
_method("test-duck-profile", lambda problem, options: Solution(Status.OK, profile=DuckProfile(problem)))
_method("test-late-mutation", _late)
_method("test-liar-law", _fake_fast_law)
_method("test-status-string", lambda problem, options: Solution("ok", profile=_plain(problem)))
_method("test-dict-profile",
        lambda problem, options: Solution(Status.OK, profile={"s": [0, 1], "path_velocity": [0, 0]}))
_method("test-none", lambda problem, options: None)
_method("test-not-solution", lambda problem, options: {"status": "ok"})
_method("test-bad-switch-point", lambda problem, options: Solution(
    Status.OK, profile=_plain(problem), details={"switching_points": [{"s": "half", "path_velocity": 1.0}]}))
_method("test-bad-iterations", lambda problem, options: Solution(
    Status.OK, profile=_plain(problem), details={"iterations": "many", "switch_count": 2.5}))
_method("test-bad-details", lambda problem, options: Solution(Status.OK, profile=_plain(problem), details=[1, 2]))
_method("test-solve-list", lambda problem, options: Solution(Status.OK, profile=_plain(problem), solve_s=[1.0, 2.0]))
_method("test-setup-nan", lambda problem, options: Solution(Status.OK, profile=_plain(problem), setup_s=float("nan")))
_method("test-message-type", lambda problem, options: Solution(Status.FAILED, message=["not", "text"]))
_method("test-hostile-message", lambda problem, options: Solution(Status.FAILED, message=HOSTILE_TEXT,
                                                                   profile=_plain(problem)))
