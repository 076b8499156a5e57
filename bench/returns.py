"""A method's return, checked where it crosses into the benchmark.

Whatever a method (built-in or plugin) returns goes through :func:`checked_solution` before it is
verified, stored or printed: a well-formed :class:`Solution` comes out as a fresh copy (the
profile rebuilt from copies of its arrays by :func:`toppbench.verify.own_profile`, numbers as
floats, the message as one printable line), and anything else as an ``error`` solution whose
message says, in one line, what was wrong. So a garbage return costs its own row, never a
traceback or a dead worker, and nothing the method still holds can change what was judged.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.solution import Solution, Status
from toppbench.results import one_line
from toppbench.verify import own_profile

COUNT_DETAILS = ("iterations", "switch_count")
"""Details that become integer columns of a result row."""


class ReturnError(ValueError):
    """A method returned something a solution cannot be; the message names the field."""


def _shown(value: Any) -> str:
    text = one_line(repr(value), 60)
    return f"{type(value).__name__} {text}"


def _seconds(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ReturnError(f"{field}: expected CPU seconds (a number), got {_shown(value)}")
    seconds = float(value)
    if not (math.isfinite(seconds) and seconds >= 0.0):
        raise ReturnError(f"{field}: expected finite CPU seconds >= 0, got {seconds!r}")
    return seconds


def _count(value: Any, field: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise ReturnError(f"{field}: expected an integer >= 0 or None, got {_shown(value)}")
    return int(value)


def _point(value: Any, field: str) -> dict[str, Any]:
    """A switching point: a mapping with finite ``s`` in [0, 1] and ``path_velocity`` >= 0."""
    if not isinstance(value, Mapping):
        raise ReturnError(f"{field}: expected a mapping with s and path_velocity, got {_shown(value)}")
    point = dict(value)
    for key, low, high in (("s", 0.0, 1.0), ("path_velocity", 0.0, math.inf)):
        number = point.get(key)
        if isinstance(number, bool) or not isinstance(number, numbers.Real) or not (
                math.isfinite(float(number)) and low <= float(number) <= high):
            raise ReturnError(f"{field}.{key}: expected a finite number from {low:g} to {high:g}, got {_shown(number)}")
        point[key] = float(number)
    return point


def _details(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ReturnError(f"details: expected a mapping, got {_shown(value)}")
    details = dict(value)
    for key in sorted(details, key=repr):
        if not isinstance(key, str):
            raise ReturnError(f"details: keys must be strings, got {_shown(key)}")
    for key in COUNT_DETAILS:
        if key in details:
            details[key] = _count(details[key], f"details.{key}")
    if "switching_point" in details and details["switching_point"] is not None:
        details["switching_point"] = _point(details["switching_point"], "details.switching_point")
    if "switching_points" in details and details["switching_points"] is not None:
        points = details["switching_points"]
        if isinstance(points, (str, bytes, Mapping)) or not hasattr(points, "__iter__"):
            raise ReturnError(f"details.switching_points: expected a list of points, got {_shown(points)}")
        details["switching_points"] = [_point(p, f"details.switching_points[{k}]") for k, p in enumerate(points)]
    return details


def _checked(value: Any) -> Solution:
    if not isinstance(value, Solution):
        raise ReturnError(f"expected a Solution, got {_shown(value)}")
    if not isinstance(value.status, Status):
        raise ReturnError(f"status: expected a Status (e.g. Status.OK), got {_shown(value.status)}")
    if not isinstance(value.message, str):
        raise ReturnError(f"message: expected a string, got {_shown(value.message)}")
    profile = None
    if value.profile is not None:
        try:
            profile = own_profile(value.profile)
        except ValueError as error:
            raise ReturnError(one_line(str(error), 300)) from None
    delivered = getattr(value, "delivered", None)
    if delivered is not None and not isinstance(delivered, DeliveredTrajectory):
        raise ReturnError(f"delivered: expected a DeliveredTrajectory or None, got {_shown(delivered)}")
    return Solution(value.status, one_line(value.message), profile, _seconds(value.setup_s, "setup_s"),
                    _seconds(value.solve_s, "solve_s"), _details(value.details), delivered)


def checked_solution(value: Any) -> Solution:
    """``value``, a method's return, as a solution the benchmark can judge and store.

    Returns
    -------
    Solution
        A fresh, validated copy of ``value``; or, when ``value`` is not a well-formed
        :class:`Solution`, one of status ``error`` without a profile whose message names the
        field (``invalid return: <field>: <what was expected>, got <what it was>``).
    """
    try:
        return _checked(value)
    except ReturnError as error:
        return Solution(Status.ERROR, f"invalid return: {error}")
    except Exception as error:  # a property of a look-alike that raises: still the method's own row
        return Solution(Status.ERROR, one_line(f"invalid return: reading it raised {type(error).__name__}: "
                                               f"{error}", 300))
