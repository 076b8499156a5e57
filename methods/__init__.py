"""TOPP methods: one module per method, registered by name in :data:`toppbench.methods.base.REGISTRY`."""

from toppbench.methods import (  # noqa: F401  (importing registers each method)
    casadi_highs,
    casadi_ipopt,
    casadi_ipqp,
    drake_toppra,
    switching,
    switching_robust,
    toppra_cpp,
    toppra_method,
)
from toppbench.methods.base import REGISTRY, Method, MethodOptions, get_method, method_names
from toppbench.methods.solution import (
    ConstantAccelerationTimeLaw,
    HermiteTimeLaw,
    PhaseProfile,
    Profile,
    SmoothPhaseProfile,
    Solution,
    Status,
    TimeLaw,
)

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
