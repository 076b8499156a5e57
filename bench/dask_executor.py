"""Running the runner's tasks on Dask (``dask.distributed``) instead of the local process pool.

The same task dicts and result rows as the local executor. What travels: a task (the problem's
validated mapping, method name, grid, options) to a worker, and a row (a flat dict) back; the
driver keeps appending and flushing rows, so resume works exactly as with the local executor.

Per-case timeouts hold on Dask too: inside the Dask worker each case runs in a forked child
process (the worker has imported Pinocchio, CasADi and toppra once; the child inherits them),
which is killed when it overstays the timeout, giving a ``timeout`` row; a child that dies gives
an ``error`` row. A lost Dask worker's case is retried once (``retries=1``) and then recorded as
``error``. The forked child dies with its Dask worker (and a LocalCluster's workers with the
driver); LocalCluster workers ignore Ctrl-C, which the driver handles.
"""

from __future__ import annotations

import logging
import os
import pickle
import select
import signal
import threading
import time
from collections.abc import Callable, Sequence

from toppbench.methods.solution import Status
from toppbench.worker import die_with_parent, failure_row, handle_task, prepare_worker


class DaskMissing(RuntimeError):
    """Dask is an optional extra."""


def _import_distributed():
    try:
        import distributed
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise DaskMissing("--executor dask needs Dask: pip install 'toppbench[dask]' "
                          "(or pip install 'dask[distributed]')") from error
    return distributed


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each LocalCluster worker as it starts: ignore Ctrl-C.

    Ctrl-C reaches the whole process group; the driver stops the cluster itself, and a worker
    interrupted on its own would print a traceback.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    # While a stopped run shuts the cluster down, a worker's heartbeat to the closed scheduler
    # fails and Dask logs it with a traceback; a lost case is an error row, not a log line.
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def run_case_with_timeout(task: dict, timeout: float, plugins: Sequence[str]) -> dict:
    """Run one task in a forked child of this (Dask) worker; a row in every outcome.

    Dask's worker processes are daemonic, and ``multiprocessing`` refuses them children, so the
    child is a plain ``os.fork`` that sends its pickled row through a pipe.
    """
    prepare_worker(plugins)  # heavy imports once per Dask worker, inherited by every child
    if task.get("kind") != "case":
        return handle_task(task, plugins)  # references: long, trusted code; no per-case timeout
    read_end, write_end = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: solve, send, leave without running the parent's clean-up
        os.close(read_end)
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the driver
            die_with_parent(parent)  # no orphan solving on when the Dask worker is gone
            data = pickle.dumps(handle_task(task, plugins))
            with os.fdopen(write_end, "wb") as stream:
                stream.write(data)
        finally:
            os._exit(0)
    os.close(write_end)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    finished = False
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            break
        ready, _, _ = select.select([read_end], [], [], min(remaining, 0.5))
        if ready:
            chunk = os.read(read_end, 1 << 20)
            if not chunk:
                finished = True  # EOF: the child is done (or dead)
                break
            chunks.append(chunk)
    os.close(read_end)
    if not finished:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return failure_row(task, Status.TIMEOUT, f"no answer within {timeout:g} s")
    _, status = os.waitpid(pid, 0)
    if chunks:
        try:
            return pickle.loads(b"".join(chunks))
        except Exception:  # a torn message: the child died mid-write
            pass
    if os.WIFSIGNALED(status):
        why = f"signal {os.WTERMSIG(status)}"
    else:
        why = f"exit code {os.WEXITSTATUS(status) if os.WIFEXITED(status) else '?'}"
    return failure_row(task, Status.ERROR, f"worker died ({why}) while solving")


def run_tasks_dask(
    tasks: Sequence[dict],
    on_result: Callable[[dict, dict], None],
    jobs: int,
    timeout: float,
    plugins: Sequence[str],
    scheduler: str | None = None,
) -> None:
    """Submit every task to a Dask cluster and hand each row to ``on_result`` as it lands.

    ``scheduler``: the address of an existing cluster (``tcp://host:8786``); without it a
    ``LocalCluster`` on 127.0.0.1 with ``jobs`` single-threaded worker processes.
    """
    if not tasks:
        return
    distributed = _import_distributed()
    cluster = None
    if scheduler is None:
        cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL,
                                           preload=[__name__])
        client = distributed.Client(cluster)
    else:
        client = distributed.Client(scheduler)
    try:
        futures = {client.submit(run_case_with_timeout, task, timeout, tuple(plugins), pure=False, retries=1): task
                   for task in tasks}
        for future in distributed.as_completed(futures):
            task = futures[future]
            try:
                row = future.result()
            except Exception as error:  # the worker was lost twice: one row, not the run
                row = failure_row(task, Status.ERROR, f"Dask: {type(error).__name__}: {error}"[:300])
            on_result(task, row)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
