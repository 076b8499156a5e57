"""Test-only methods, registered when imported (the runner's workers import it as a plugin).

Environment switches (inherited by the workers):

* ``TOPPBENCH_TEST_IMPORT_DELAY``: seconds this module sleeps when imported, like a worker
  importing heavy libraries on a loaded machine;
* ``TOPPBENCH_TEST_MARKS``: a folder where ``test-sleep`` leaves a file named by its pid when it
  starts, so a test knows which processes are busy.
"""

import ctypes
import os
import time
from pathlib import Path

import numpy as np

from toppbench.methods.base import MethodOptions, get_method, register
from toppbench.methods.solution import PhaseProfile, Solution, Status

time.sleep(float(os.environ.get("TOPPBENCH_TEST_IMPORT_DELAY", "0")))


@register("test-sleep")
class SleepForever:
    name = "test-sleep"
    uses_grid = False

    def solve(self, problem, options):
        marks = os.environ.get("TOPPBENCH_TEST_MARKS")
        if marks:
            (Path(marks) / str(os.getpid())).touch()
        while True:
            time.sleep(1.0)


@register("test-exit")
class ExitAbruptly:
    name = "test-exit"
    uses_grid = False

    def solve(self, problem, options):
        os._exit(3)


@register("test-segfault")
class Segfault:
    name = "test-segfault"
    uses_grid = False

    def solve(self, problem, options):
        ctypes.string_at(0)


@register("test-raise")
class Raise:
    name = "test-raise"
    uses_grid = False

    def solve(self, problem, options):
        raise RuntimeError("planted failure")


@register("test-slow")
class Slow:
    """toppra, after a pause: long enough to kill a run in the middle."""

    name = "test-slow"
    uses_grid = True

    def solve(self, problem, options):
        time.sleep(0.4)
        return get_method("toppra").solve(problem, MethodOptions(grid=options.grid))


@register("test-overflow")
class Overflow:
    """A finite profile so fast that ṡ² overflows: every recomputed torque is NaN."""

    name = "test-overflow"
    uses_grid = False

    def solve(self, problem, options):
        s = np.array([0.0, 0.3, 0.7, 1.0])
        speed = np.array([problem.start_path_speed, 1e155, 1e155, problem.end_path_speed])
        return Solution(Status.OK, profile=PhaseProfile(s, speed))


@register("test-slow-warm-up")
class SlowWarmUp:
    """toppra behind a one-time warm-up of several seconds, like numba compiling with an empty cache."""

    name = "test-slow-warm-up"
    uses_grid = True

    def warm_up(self):
        time.sleep(float(os.environ.get("TOPPBENCH_TEST_WARM_UP", "6")))
        return 0.0

    def solve(self, problem, options):
        return get_method("toppra").solve(problem, MethodOptions(grid=options.grid))


@register("test-gate")
class Gate:
    """toppra once a gate file exists (``TOPPBENCH_TEST_GATE``): a run held open for as long as a
    test needs, however loaded the machine. It touches ``<gate>.waiting`` when it starts waiting."""

    name = "test-gate"
    uses_grid = True

    def solve(self, problem, options):
        gate = os.environ.get("TOPPBENCH_TEST_GATE")
        if gate:
            Path(gate + ".waiting").touch()
            deadline = time.monotonic() + 600.0
            while not Path(gate).exists() and time.monotonic() < deadline:
                time.sleep(0.05)
        return get_method("toppra").solve(problem, MethodOptions(grid=options.grid))
