"""TOPP methods: one module per method, registered by name in :data:`toppbench.methods.base.REGISTRY`."""

from toppbench.methods import casadi_highs, casadi_ipopt, casadi_ipqp, switching, switching_robust, toppra_method  # noqa: F401  (importing registers each method)
from toppbench.methods import drake_toppra, toppra_cpp  # noqa: F401  (peer libraries; unsupported when not installed)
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
