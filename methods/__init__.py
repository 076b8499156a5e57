"""TOPP methods: one module per method, registered by name in :data:`toppbench.methods.base.REGISTRY`."""

from toppbench.methods import (  # noqa: F401  (importing registers each method)
    drake_toppra,
    switching,
    switching_robust,
    toppra_cpp,
    toppra_method,
)
from toppbench.methods.base import REGISTRY, Method, MethodOptions, get_method, method_names
from toppbench.methods.casadi import highs, ipopt, ipqp  # noqa: F401
from toppbench.methods.solution import PhaseProfile, Profile, SmoothPhaseProfile, Solution, Status
from toppbench.methods.time_law import ConstantAccelerationTimeLaw, HermiteTimeLaw, TimeLaw

__all__ = [
    "ConstantAccelerationTimeLaw",
    "HermiteTimeLaw",
    "REGISTRY",
    "Method",
    "MethodOptions",
    "PhaseProfile",
    "Profile",
    "SmoothPhaseProfile",
    "Solution",
    "Status",
    "TimeLaw",
    "get_method",
    "method_names",
]
