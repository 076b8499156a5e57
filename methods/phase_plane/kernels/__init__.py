"""The compiled kernels of the phase-plane engine (numba, ``cache=True``), one concept a module.

- :mod:`~toppbench.methods.phase_plane.kernels.settings`: what the kernels take and share with Python,
  without numba: the table's arrays (:class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`),
  a branch's start and settings, :data:`~toppbench.methods.phase_plane.kernels.settings.ZERO_INERTIA`.
- :mod:`~toppbench.methods.phase_plane.kernels.table`: the table's evaluation (a point, a row, a column, many
  points) and the table build's transform.
- :mod:`~toppbench.methods.phase_plane.kernels.rows`: one point's rows: a row's value, its s̈ at its limit,
  the s̈ interval, the determining row.
- :mod:`~toppbench.methods.phase_plane.kernels.mvc`: the maximum-velocity curve, the switch function Δ and
  the feasibility presolve's gaps.
- :mod:`~toppbench.methods.phase_plane.kernels.hermite`: knot curves (cubic Hermite in b = ṡ²) and the
  Hermite time law.
- :mod:`~toppbench.methods.phase_plane.kernels.runge_kutta`: the Dormand–Prince step of a branch.
- :mod:`~toppbench.methods.phase_plane.kernels.events`: a branch's event functions, their slots and kinds,
  the stop kinds, and the location of a crossing inside a step.
- :mod:`~toppbench.methods.phase_plane.kernels.branch`: the branch integrator (``integrate_branch``).
- :mod:`~toppbench.methods.phase_plane.kernels.excess`: the rows' excess over their limits on a profile.
- :mod:`~toppbench.methods.phase_plane.kernels.singular`: the switching-point search's root finding (Brent)
  and singular points.

Importing this package (or :mod:`~toppbench.methods.phase_plane.kernels.settings`) does not import numba:
importing the methods stays cheap. numba is imported (and the kernels compiled, or loaded from
numba's on-disk cache) only when a kernel module is, on first use of the compiled engine, see
:func:`toppbench.methods.phase_plane.integrator.warm_up`. Where the package directory is not writable numba
falls back to a user-wide cache directory; ``NUMBA_CACHE_DIR`` overrides both. numba keys each cached
kernel on its own file only, while the kernels call kernels of the other modules: importing this package
drops every module's cache when any module's source changed
(:func:`toppbench.methods.compilation.drop_stale_kernel_caches`).

The table layout is :class:`toppbench.methods.phase_plane.PathTable`'s: a point is an array
(6, R) with a, b, c, d, e of every row (see :class:`toppbench.methods.phase_plane.RowCoefficients`),
then dq/ds in the first dof entries.
"""

from pathlib import Path as _Path

from toppbench.methods.compilation import drop_stale_kernel_caches as _drop_stale_kernel_caches

_drop_stale_kernel_caches(_Path(__file__).parent)
