"""What runs in a worker process: its preparation, one task's row, and the local worker's loop.

Both executors run tasks through :func:`handle_task`: the local pool's workers
(:func:`worker_main`, driven by :mod:`toppbench.runner`) and Dask's (:mod:`toppbench.dask_executor`).
A task that gives no answer becomes :func:`failure_row`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from toppbench.case import base_row, solve_case
from toppbench.methods.solution import Status
from toppbench.plugins import import_plugin

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS")
PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>

# What a local worker sends back: (READY,) once prepared, (COMPILING,) while a task's method
# compiles for the first time in the process, (STARTED,) on taking a task, (ROW, row).
READY, COMPILING, STARTED, ROW = "ready", "compiling", "started", "row"

_PREPARED: set[tuple[str, ...]] = set()


COMPILE_SECONDS: dict[str, float] = {}
"""CPU seconds each method spent compiling in this process (see methods.base.warm_up)."""


def prepare_worker(plugins: Sequence[str] = ()) -> None:
    """Pin BLAS/OpenMP threads, import the methods and heavy libraries and any plugin modules
    (once per process)."""
    key = tuple(plugins)
    if key in _PREPARED:
        return
    for variable in THREAD_VARIABLES:
        os.environ[variable] = "1"
    import toppbench.methods  # noqa: F401  (registers the built-in methods)

    for module in plugins:
        import_plugin(module)
    try:
        import casadi  # noqa: F401
        import toppra  # noqa: F401
    except ImportError:  # pragma: no cover - a partial install still runs what it can
        pass
    _PREPARED.add(key)


def needs_warm_up(task: dict) -> bool:
    """Whether ``task`` is a case whose method has not been warmed up in this process yet."""
    return task.get("kind") == "case" and task["method"] not in COMPILE_SECONDS


def warm_up_for(task: dict) -> None:
    """One-time JIT compilation (or loading numba's disk cache) before the method's first case
    in this process, so that no case's setup or solve time carries it."""
    if not needs_warm_up(task):
        return
    from toppbench.methods.base import REGISTRY, warm_up

    factory = REGISTRY.get(task["method"])
    COMPILE_SECONDS[task["method"]] = warm_up(factory()) if factory is not None else 0.0


def handle_task(task: dict, plugins: Sequence[str] = ()) -> dict:
    """The row for one task (a case or a reference), wherever it runs."""
    prepare_worker(plugins)
    handler = _TASK_KINDS[task["kind"]]
    warm_up_for(task)
    row = handler(task)
    if task.get("kind") == "case":  # this worker's one-time compile cost of the method, apart from its times
        row["compile_s"] = COMPILE_SECONDS.get(task["method"], 0.0)
    return row


def die_with_parent(parent: int) -> None:
    """End this process as soon as ``parent`` (the process that started it) ends.

    On Linux the kernel's parent-death signal does it even when the parent is SIGKILLed;
    elsewhere a daemon thread polls the parent's pid once a second.
    """
    try:
        armed = ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):  # not Linux
        armed = False
    if os.getppid() != parent:  # the parent ended before the signal was armed
        os._exit(1)
    if not armed:
        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def worker_main(connection, plugins: Sequence[str], parent: int) -> None:
    """A local worker: prepare once, say so, then acknowledge and solve tasks until told to stop."""
    # Ctrl-C reaches the whole process group; the driver decides, and stops its workers itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)
    prepare_worker(plugins)
    connection.send((READY,))
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        if needs_warm_up(task):  # the compile is not the case's: its clock starts after it
            connection.send((COMPILING,))
            warm_up_for(task)
        connection.send((STARTED,))
        connection.send((ROW, handle_task(task, plugins)))


def _reference_task(task: dict) -> dict:
    from toppbench.reference import reference_row

    return reference_row(task)


_TASK_KINDS: dict[str, Callable[[dict], dict]] = {"case": solve_case, "reference": _reference_task}
"""The row of each kind of task (``task["kind"]``: :func:`toppbench.case.task_of`,
:func:`toppbench.reference.reference_tasks`)."""


def failure_row(task: Mapping[str, Any], status: Status, message: str) -> dict[str, Any]:
    """The row of a task that gave no answer (its worker timed out or died), so the run goes on.

    A case's row carries ``status`` (``timeout``, ``error``) and ``message``; a reference task's
    row is an unconfirmed reference for its problem, with the reason as its note.
    """
    if task["kind"] == "reference":
        return {"problem": task["problem"], "confirmed": False, "note": f"{status.value}: {message}",
                "problem_hash": task.get("problem_hash", "")}
    return {**base_row(task), "status": status.value, "verified": False, "message": message}
