"""The runner: every case of a suite on a pool of persistent worker processes.

* Workers are spawned once (Pinocchio, CasADi and toppra are imported once per worker), with
  BLAS/OpenMP threads pinned to 1, and take one case at a time over a pipe.
* Each case has a timeout. A case that overstays it, or whose worker dies (segfault,
  ``os._exit``, OOM kill), becomes one ``timeout``/``error`` row; the worker is replaced and
  the run goes on.
* Every finished row is appended and flushed at once; a run started again skips the cases
  already in the results file (``--rerun`` solves them again and replaces their rows), if
  they were measured on this machine and environment (:mod:`toppbench.run_identity`).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait
from pathlib import Path as FilePath
from typing import Any, Callable, Sequence

from toppbench.case import failure_row, solve_case, task_of
from toppbench.plugins import import_plugin
from toppbench.results import ResultsFile
from toppbench.run_identity import claim_results_folder, portable_suite_file, run_record
from toppbench.suite import SUITES_DIR, Suite
from toppbench.methods.solution import Status

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS")
RESULTS_ROOT = FilePath("results")


_PREPARED: set[tuple[str, ...]] = set()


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


def handle_task(task: dict, plugins: Sequence[str] = ()) -> dict:
    """The row for one task (a case or a reference), wherever it runs."""
    prepare_worker(plugins)
    handler = solve_case if task.get("kind") == "case" else _TASK_KINDS[task["kind"]]
    return handler(task)


def _worker_main(connection, plugins: Sequence[str]) -> None:
    """A local worker: prepare once, then solve tasks until told to stop."""
    prepare_worker(plugins)
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        connection.send(handle_task(task, plugins))


def _reference_task(task: dict) -> dict:
    from toppbench.reference import reference_row

    return reference_row(task)


_TASK_KINDS: dict[str, Callable[[dict], dict]] = {"reference": _reference_task}


class _Worker:
    def __init__(self, context, plugins: Sequence[str]) -> None:
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, tuple(plugins)), daemon=True)
        self.process.start()
        child.close()
        self.task: dict | None = None
        self.started = 0.0

    def give(self, task: dict) -> None:
        self.task = task
        self.started = time.monotonic()
        self.connection.send(task)

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.process.kill()
        else:
            try:
                self.connection.send(None)
            except (BrokenPipeError, OSError):
                pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()


@dataclass
class Progress:
    """A bar with ETA on a terminal, one plain line per case elsewhere (CI)."""

    total: int
    stream: Any = sys.stderr
    done: int = 0
    started: float = 0.0

    def __post_init__(self) -> None:
        self.started = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def update(self, label: str) -> None:
        self.done += 1
        elapsed = time.monotonic() - self.started
        eta = elapsed / self.done * (self.total - self.done)
        if self.tty:
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                              f"{elapsed:6.1f}s ETA {eta:6.1f}s ")
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(f"[{self.done}/{self.total}] {label} ({elapsed:.1f}s, ETA {eta:.1f}s)\n")
        self.stream.flush()


EXECUTORS = ("local", "dask")


def run_tasks(
    tasks: Sequence[dict],
    on_result: Callable[[dict, dict], None],
    jobs: int = 2,
    timeout: float = 120.0,
    plugins: Sequence[str] = (),
    on_failure: Callable[[dict, Status, str], dict] = failure_row,
    executor: str = "local",
    scheduler: str | None = None,
) -> None:
    """Run ``tasks`` on ``jobs`` workers; ``on_result(task, row)`` gets every row in turn.

    ``executor``: ``"local"`` (the process pool below) or ``"dask"``
    (:func:`toppbench.dask_executor.run_tasks_dask`, on ``scheduler`` or a LocalCluster).
    """
    if not tasks:
        return
    if executor == "dask":
        from toppbench.dask_executor import run_tasks_dask

        for variable in THREAD_VARIABLES:
            os.environ[variable] = "1"  # inherited by LocalCluster's worker processes
        run_tasks_dask(tasks, on_result, jobs, timeout, plugins, on_failure, scheduler)
        return
    if executor != "local":
        raise ValueError(f"executor: unknown {executor!r} (valid: {', '.join(EXECUTORS)})")
    for variable in THREAD_VARIABLES:
        os.environ[variable] = "1"  # inherited by the spawned workers before they import numpy
    context = multiprocessing.get_context("spawn")
    pending = deque(tasks)
    workers = [_Worker(context, plugins) for _ in range(min(jobs, len(tasks)))]
    try:
        while pending or any(w.task is not None for w in workers):
            for worker in workers:
                if worker.task is None and pending:
                    worker.give(pending.popleft())
            busy = [w for w in workers if w.task is not None]
            wait([w.connection for w in busy] + [w.process.sentinel for w in busy], timeout=0.2)
            for index, worker in enumerate(workers):
                if worker.task is None:
                    continue
                task = worker.task
                row = None
                replace = False
                try:
                    if worker.connection.poll():
                        row = worker.connection.recv()
                except (EOFError, OSError):
                    row = None
                if row is None and not worker.process.is_alive():
                    code = worker.process.exitcode
                    why = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                    row = on_failure(task, Status.ERROR, f"worker died ({why}) while solving")
                    replace = True
                elif row is None and time.monotonic() - worker.started > timeout:
                    row = on_failure(task, Status.TIMEOUT, f"no answer within {timeout:g} s")
                    replace = True
                if row is None:
                    continue
                worker.task = None
                if replace:
                    worker.stop(kill=True)
                    workers[index] = _Worker(context, plugins)
                on_result(task, row)
    finally:
        for worker in workers:
            worker.stop(kill=worker.task is not None)


def results_dir(suite: Suite, root: FilePath | str | None = None) -> FilePath:
    return FilePath(root if root is not None else RESULTS_ROOT) / suite.name


def run_suite(
    suite: Suite,
    results: FilePath | str | None = None,
    jobs: int = 2,
    rerun: bool = False,
    only_method: str | None = None,
    only_problem: str | None = None,
    timeout: float | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    compute_references: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
) -> FilePath:
    """Run every case of ``suite`` not yet in ``<results>/<suite>/results.csv``; returns that file."""
    from toppbench.reference import ReferenceTable, reference_tasks

    directory = results_dir(suite, results)
    directory.mkdir(parents=True, exist_ok=True)
    # Resume only rows of this machine and environment; others are moved aside (run_identity).
    claim_results_folder(directory, run_record(suite.name, portable_suite_file(suite.file, SUITES_DIR), jobs, executor))
    references = ReferenceTable(directory / "reference.csv")
    limit = suite.timeout if timeout is None else timeout
    if compute_references:
        missing = [p for p in suite.problems if not references.has(p.name)
                   and (only_problem is None or p.name == only_problem)]
        if missing:
            tasks = reference_tasks(missing)
            bar = Progress(len(tasks)) if progress else None

            def store(task: dict, row: dict) -> None:
                references.append(row)
                if bar:
                    bar.update(f"reference {row['problem']}: {row.get('reference_duration')}")

            run_tasks(tasks, store, jobs=jobs, timeout=max(limit, 600.0), plugins=plugins,
                      on_failure=lambda task, status, message: {"problem": task["problem"], "confirmed": False,
                                                                "note": f"{status.value}: {message}"},
                      executor=executor, scheduler=scheduler)
    store_file = ResultsFile(directory / "results.csv")
    cases = suite.cases(only_method, only_problem)
    if rerun:
        store_file.drop(case.key for case in cases)
    todo = [case for case in cases if not store_file.has(case.key)]
    if progress:
        sys.stderr.write(f"toppbench: solving {len(todo)} of {len(cases)} cases on this machine"
                         f" ({len(cases) - len(todo)} already measured here by an earlier run)\n")
    bar = Progress(len(todo)) if progress else None
    tasks = [task_of(case, references.duration(case.problem.name)) for case in todo]

    def write(task: dict, row: dict) -> None:
        store_file.append(row)
        if bar:
            bar.update(f"{row['problem']} {row['method']} {row['grid'] or '-'}: {row['status']}"
                       f"{' verified' if row['verified'] else ''}")

    run_tasks(tasks, write, jobs=jobs, timeout=limit, plugins=plugins, executor=executor, scheduler=scheduler)
    # Rows land in finishing order; once all are in, put them in the suite's case order.
    store_file.reorder(case.key for case in suite.cases())
    return store_file.file
