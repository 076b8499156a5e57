"""Watching the runner's processes from a test (Linux /proc), with generous limits."""

import os
import signal
import subprocess
import time
from pathlib import Path


def wait_for_rows(csv_file: Path, rows: int, process: subprocess.Popen, limit: float = 180.0) -> None:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if csv_file.exists() and len(csv_file.read_text().splitlines()) >= rows + 1:
            return
        assert process.poll() is None, "the run ended before it wrote the rows"
        time.sleep(0.05)
    raise AssertionError(f"fewer than {rows} rows after {limit} s")


def running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's zombie may wait for a reaper that never comes)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def wait_gone(pids, limit: float = 60.0) -> list[int]:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and any(running(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if running(p)]


def kill_all(pids) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def default_interrupt() -> None:
    """``preexec_fn`` for a child that must take Ctrl-C as a terminal's foreground job does: a
    shell without job control (a CI script's background job) starts it with SIGINT ignored, the
    child would inherit that, and Python installs no KeyboardInterrupt handler then."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
