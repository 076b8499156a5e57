"""The runner: every case of a suite on a pool of persistent worker processes.

* Workers are spawned once (Pinocchio, CasADi and toppra are imported once per worker), with
  BLAS/OpenMP threads pinned to 1, and take one case at a time over a pipe (what runs in
  them: :mod:`toppbench.worker`).
* Each case has a timeout, counted from the moment its worker has received it (and, before a
  method's first case in a worker, compiled the method's kernels: apart, see COMPILE_LIMIT): a worker gets a
  case only once it has said it is ready (its imports done), and acknowledges each case it
  takes, so a replacement worker's start-up is never charged to a case.
* A case that overstays its timeout, or whose worker dies (segfault, ``os._exit``, OOM kill),
  becomes one ``timeout``/``error`` row; the worker is replaced and the run goes on.
* Workers die with their driver, however it ends (SIGKILL included), and ignore Ctrl-C: the
  driver stops them and keeps every row already written.
* Every finished row is appended and flushed at once; an interrupted run started again skips
  the cases already in the results file if they were measured on this machine and
  environment, and a complete run is measured again (:mod:`toppbench.run_identity`);
  ``--rerun`` solves the chosen cases again and replaces their rows. A row whose problem,
  grid, options or plugin changed since (:mod:`toppbench.spec_hash`) is solved again. A run
  holds its results folder's lock (:mod:`toppbench.folder`) from start to end.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from multiprocessing.connection import wait
from pathlib import Path as FilePath
from typing import Any

from toppbench.case import task_of
from toppbench.folder import locked_folder
from toppbench.methods.solution import Status
from toppbench.plugins import imported, plugin_of
from toppbench.profile_store import save_case_profile
from toppbench.results import COLUMNS, ResultsFile, check_table, load_rows, row_key
from toppbench.run_identity import claim_results_folder, portable_suite_file, run_record, write_run_record
from toppbench.spec_hash import case_hash
from toppbench.suite import SUITES_DIR, Suite, grid_label
from toppbench.worker import COMPILING, READY, STARTED, THREAD_VARIABLES, failure_row, worker_main

RESULTS_ROOT = FilePath("results")
# Seconds a new worker may take to import Pinocchio, CasADi, toppra and the plugins (a few
# seconds on an idle machine; far more on a loaded one), and to acknowledge a case.
STARTUP_LIMIT = 600.0
COMPILE_LIMIT = 3600.0
"""Seconds a worker may spend on a method's one-time JIT compilation before its first case
(tens of CPU seconds with an empty numba cache, several times that on a loaded machine): apart
from the case's own timeout, which starts once the method is ready."""


class WorkerStartupError(RuntimeError):
    """A worker process died or hung before it could take a case (a broken plugin or install)."""


class _Worker:
    """A worker process and the case it holds; its clock starts when it acknowledges the case."""

    def __init__(self, context, plugins: Sequence[str]) -> None:
        self.connection, child = context.Pipe()
        self.process = context.Process(target=worker_main, args=(child, tuple(plugins), os.getpid()), daemon=True)
        self.process.start()
        child.close()
        self.spawned = time.monotonic()
        self.ready = False
        self.task: dict | None = None
        self.given = 0.0
        self.started: float | None = None
        self.compiling = False

    def give(self, task: dict) -> None:
        self.task = task
        self.given = time.monotonic()
        self.started = None
        self.compiling = False
        self.connection.send(task)

    def receive(self) -> dict | None:
        """Read what the worker has sent; the row of its case once it is there.

        Raises EOFError or OSError if the worker is gone.
        """
        while self.connection.poll():
            message = self.connection.recv()
            if message[0] == READY:
                self.ready = True
            elif message[0] == COMPILING:
                self.compiling = True
            elif message[0] == STARTED:
                self.started = time.monotonic()
            else:
                return message[1]
        return None

    def death(self) -> str:
        code = self.process.exitcode
        return f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"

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
    stream: Any = None
    """Where to write; None is the standard error stream at the time the bar is made (not at
    import, when a test harness may have replaced it with a stream it later closes)."""
    done: int = 0
    started: float = 0.0

    def __post_init__(self) -> None:
        if self.stream is None:
            self.stream = sys.stderr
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
        run_tasks_dask(tasks, on_result, jobs, timeout, plugins, scheduler)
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
                if worker.ready and worker.task is None and pending:
                    worker.give(pending.popleft())
            wait([w.connection for w in workers] + [w.process.sentinel for w in workers], timeout=0.2)
            for index, worker in enumerate(workers):
                task = worker.task
                try:
                    row = worker.receive()
                except (EOFError, OSError):  # the worker is gone; its sentinel tells how
                    row = None
                now = time.monotonic()
                if row is None and not worker.ready:
                    if not worker.process.is_alive():
                        raise WorkerStartupError(f"a worker process died while importing the methods and plugins "
                                                 f"({worker.death()}); try: python -c 'import toppbench.methods'")
                    if now - worker.spawned > STARTUP_LIMIT:
                        raise WorkerStartupError(f"a worker process did not start within {STARTUP_LIMIT:g} s")
                    continue
                if task is None:  # idle (a row comes only for a task given)
                    if not worker.process.is_alive():  # an idle worker was killed: start another
                        workers[index] = _Worker(context, plugins)
                    continue
                replace = False
                if row is None and not worker.process.is_alive():
                    row = failure_row(task, Status.ERROR, f"worker died ({worker.death()}) while solving")
                    replace = True
                elif row is None and worker.started is not None and now - worker.started > timeout:
                    row = failure_row(task, Status.TIMEOUT, f"no answer within {timeout:g} s")
                    replace = True
                elif (row is None and worker.started is None
                      and now - worker.given > (COMPILE_LIMIT if worker.compiling else STARTUP_LIMIT)):
                    limit, what = ((COMPILE_LIMIT, "compile the method") if worker.compiling
                                   else (STARTUP_LIMIT, "take the case"))
                    row = failure_row(task, Status.TIMEOUT, f"the worker did not {what} within {limit:g} s")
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
            worker.stop(kill=worker.task is not None or not worker.ready)


def results_dir(suite: Suite, root: FilePath | str | None = None) -> FilePath:
    return FilePath(root if root is not None else RESULTS_ROOT) / suite.name


def shipped_references(suite: Suite) -> FilePath | None:
    """The reference optima a built-in suite ships as package data, ``suites/<stem>/reference.csv``, if any."""
    file = FilePath(suite.file)
    if file.resolve().parent != SUITES_DIR.resolve():
        return None
    shipped = SUITES_DIR / file.stem / "reference.csv"
    return shipped if shipped.is_file() else None


def _seed_references(directory: FilePath, suite: Suite) -> None:
    """A results folder without references starts from the suite's shipped ones (optima do not
    depend on the machine; computing them is most of a small suite's run)."""
    shipped = shipped_references(suite)
    target = directory / "reference.csv"
    if shipped is not None and not target.exists():
        staged = directory / ".reference.csv.tmp"
        staged.write_bytes(shipped.read_bytes())
        os.replace(staged, target)  # never a half-copied table


def run_suite(
    suite: Suite,
    results: FilePath | str | None = None,
    jobs: int = 2,
    rerun: bool = False,
    only_method: Collection[str] | str | None = None,
    only_problem: Collection[str] | str | None = None,
    timeout: float | None = None,
    plugins: Sequence[str] = (),
    progress: bool = True,
    compute_references: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
) -> FilePath:
    """Run every case of ``suite`` not yet in ``<results>/<suite>/results.csv``; returns that file.

    Holds the results folder's lock from start to end. ``only_method`` / ``only_problem``: a
    name or a collection of names to run (None: every one).

    Raises
    ------
    FolderError
        The folder is held by another command, cannot be written, or holds a file that is not
        of the current schema.
    """
    with locked_folder(results_dir(suite, results)) as directory:
        return _run_in_folder(directory, suite, jobs, rerun, only_method, only_problem, timeout, plugins, progress,
                              compute_references, executor, scheduler)


def _run_in_folder(
    directory: FilePath,
    suite: Suite,
    jobs: int,
    rerun: bool,
    only_method: Collection[str] | str | None,
    only_problem: Collection[str] | str | None,
    timeout: float | None,
    plugins: Sequence[str],
    progress: bool,
    compute_references: bool,
    executor: str,
    scheduler: str | None,
) -> FilePath:
    from toppbench.reference import ReferenceTable, reference_tasks

    # A corrupt results file is refused as it is, before a foreign one would be moved aside.
    check_table(directory / "results.csv", COLUMNS, older=True)
    used = {case.method for case in suite.cases(only_method, only_problem)}
    records = [plugin.record() for plugin in imported(plugins)]  # imported here too, to record them
    # Resume only an interrupted run of this machine and environment; others are moved aside (run_identity).
    record = run_record(suite.name, portable_suite_file(suite.file, SUITES_DIR), jobs, executor, records)
    claim_results_folder(directory, record, keep_complete=rerun)
    store_file = ResultsFile(directory / "results.csv")  # a corrupt file stops the run before any work
    _seed_references(directory, suite)
    references = ReferenceTable(directory / "reference.csv")
    limit = suite.timeout if timeout is None else timeout
    if compute_references:
        selected = {case.problem.name for case in suite.cases(None, only_problem)}
        missing = [p for p in suite.problems if not references.has(p.name, p.spec_hash) and p.name in selected]
        if missing:
            tasks = reference_tasks(missing, suite.reference_candidates)
            bar = Progress(len(tasks)) if progress else None

            def store(task: dict, row: dict) -> None:
                references.put({**row, "problem_hash": task["problem_hash"]})
                if bar:
                    bar.update(f"reference {row['problem']}: {row.get('reference_duration')}")

            run_tasks(tasks, store, jobs=jobs, timeout=max(limit, 600.0), plugins=plugins,
                      executor=executor, scheduler=scheduler)
    cases = suite.cases(only_method, only_problem)
    hashes = {case.key: case_hash_of(case) for case in cases}
    if rerun:
        store_file.drop(case.key for case in cases)
    else:  # rows of a problem, grid or options that changed since: solved again, replaced
        stale = store_file.drop(key for key, value in _stored_hashes(store_file).items()
                                if key in hashes and value != hashes[key])
        if stale and progress:
            sys.stderr.write(f"toppbench: {stale} rows were measured for a problem, method options or plugin that "
                             "changed since; solving them again\n")
    todo = [case for case in cases if not store_file.has(case.key)]
    if progress:
        sys.stderr.write(f"toppbench: solving {len(todo)} of {len(cases)} cases on this machine"
                         f" ({len(cases) - len(todo)} already measured here by an earlier run)\n")
    bar = Progress(len(todo)) if progress else None
    tasks = [task_of(case, references.duration(case.problem.name, case.problem.spec_hash)) for case in todo]
    labels = {method: getattr(plugin_of(method), "label", "") for method in sorted(used)}

    def write(task: dict, row: dict) -> None:
        save_case_profile(directory, row)  # pops the profile arrays off the row
        row["case_hash"] = hashes[(task["problem"], task["method"], grid_label(task["grid"]), task["repeat"])]
        row["plugin"] = labels.get(task["method"], "")
        store_file.append(row)
        if bar:
            bar.update(f"{row['problem']} {row['method']} {row['grid'] or '-'}: {row['status']}"
                       f"{' verified' if row['verified'] else ''}")

    run_tasks(tasks, write, jobs=jobs, timeout=limit, plugins=plugins, executor=executor, scheduler=scheduler)
    # Rows land in finishing order; once all are in, put them in the suite's case order.
    store_file.reorder(case.key for case in suite.cases())
    every = {case.key: case_hash_of(case) for case in suite.cases()}
    stored = _stored_hashes(store_file)
    complete = all(stored.get(key) == value for key, value in every.items())
    write_run_record(directory, {**json.loads((directory / "run.json").read_text()), "complete": complete})
    return store_file.file


def case_hash_of(case) -> str:
    """:func:`toppbench.spec_hash.case_hash` of a suite case, with the plugin that registered its method."""
    plugin = plugin_of(case.method)
    return case_hash(case.problem.spec_hash, case.method, case.grid, case.options, plugin.label if plugin else "")


def _stored_hashes(store_file: ResultsFile) -> dict[tuple[str, str, str, int], str]:
    """Each stored row's case hash by key ('' for a row written before hashes were recorded)."""
    return {row_key(row): str(row["case_hash"]) for _, row in load_rows(store_file.file).iterrows()}
