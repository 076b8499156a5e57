"""Test-only methods, registered when imported (the runner's workers import it as a plugin)."""

import ctypes
import os
import time

from toppbench.methods.base import MethodOptions, get_method, register


@register("test-sleep")
class SleepForever:
    name = "test-sleep"
    uses_grid = False

    def solve(self, problem, options):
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
