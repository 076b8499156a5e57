"""toppbench's binding of the C++ toppra library: :class:`Problem` (one TOPP-RA instance)."""

from toppbench_toppra_cpp._core import Problem

__all__ = ["Problem"]
