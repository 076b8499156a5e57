"""Who measured a results folder: the run's fingerprint, and resuming only on the same machine.

``results/<suite>/run.json`` describes the machine and environment that measured the rows of
``results.csv`` next to it: CPU, core count, Python and package versions (toppbench's own
included), a hash of the host name, and toppbench's git commit when there is one. Its
``fingerprint`` hashes the fields that make timings comparable (everything but the date and the
commit); ``plugins`` lists every plugin the run imported (name, SHA-256, methods), and
``complete`` says whether the run ended with a row for every case. A run resumes a folder only
when it was interrupted (not complete) and the fingerprints agree; otherwise the old rows are
moved aside (``results.<old fingerprint>.csv`` and ``run.<old fingerprint>.json``) and the run
starts fresh, saying so in one line. Host name and CPU model do not identify a machine (in a
container or a cloud many share them), so a complete run is never resumed: it is measured again.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import socket
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path as FilePath
from typing import Any, TextIO

PACKAGE_DIR = FilePath(__file__).resolve().parent
DEPENDENCIES = ("numpy", "scipy", "pin", "casadi", "toppra", "pandas", "matplotlib", "example-robot-data-loaders",
                "drake", "cmeel-toppra", "toppbench-toppra-cpp")  # the last three: the peer methods (optional)
# Fields of run.json's "machine" that decide whether two runs' timings are comparable.
IDENTITY_FIELDS = ("host_id", "cpu", "cores", "architecture", "system", "python", "packages")
SOURCE_PATHS = ("bench", "methods", "robots", "pyproject.toml")  # what "dirty" looks at
UNIDENTIFIED = "unidentified"
GIT_TIMEOUT_S = 10.0


def toppbench_version() -> str:
    """The installed distribution's version (``0+unknown`` when run from an uninstalled tree)."""
    try:
        return metadata.version("toppbench")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(PACKAGE_DIR), *args], capture_output=True, text=True,
                              timeout=GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):  # no git, or it hangs: no commit, never a failure
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_commit() -> dict[str, Any] | None:
    """``{"commit": sha, "dirty": bool}`` when toppbench runs from a git checkout, else None.

    An installed copy inside someone's work tree (a venv under a repository) is not that
    repository's commit: the package's own ``__init__.py`` must be tracked there.
    """
    if _git("ls-files", "--error-unmatch", "__init__.py") is None:
        return None
    commit = _git("rev-parse", "HEAD")
    top = _git("rev-parse", "--show-toplevel")
    if not commit or not top:
        return None
    status = _git("-C", top, "status", "--porcelain", "--untracked-files=no", "--", *SOURCE_PATHS)
    return {"commit": commit, "dirty": bool(status)}


def version_line() -> str:
    """``toppbench 0.1.0`` plus the git commit when there is one (for ``--version``)."""
    commit = git_commit()
    suffix = "" if commit is None else f" (git {commit['commit'][:12]}{', modified' if commit['dirty'] else ''})"
    return f"toppbench {toppbench_version()}{suffix}"


def cpu_name() -> str:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return cpu


def machine_info() -> dict[str, Any]:
    """Machine and package versions of this process (the host name only as a short hash)."""
    packages: dict[str, str | None] = {"toppbench": toppbench_version()}
    for name in DEPENDENCIES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "host_id": hashlib.sha256(socket.gethostname().encode()).hexdigest()[:12],
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "architecture": platform.machine(),
        "system": platform.system(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": dict(sorted(packages.items())),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def fingerprint(machine: Mapping[str, Any]) -> str:
    """A short hash of the identity fields of a ``machine`` record."""
    identity = {name: machine.get(name) for name in IDENTITY_FIELDS}
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


def portable_suite_file(file: str | FilePath, suites_dir: FilePath) -> str:
    """The suite file as run.json records it: never an absolute path.

    A built-in suite is ``suites/<name>.toml``; a file under the working directory its path
    relative to it; any other file its name.
    """
    path = FilePath(file).resolve()
    for root, prefix in ((suites_dir.resolve(), FilePath("suites")), (FilePath.cwd().resolve(), FilePath("."))):
        try:
            return (prefix / path.relative_to(root)).as_posix()
        except ValueError:
            continue
    return path.name


def run_record(suite_name: str, suite_file: str, jobs: int, executor: str,
               plugins: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    """The run.json content of a run starting now (``complete`` False until it ends with a row
    for every case; ``plugins``: each plugin's record, :meth:`toppbench.plugins.Plugin.record`)."""
    machine = machine_info()
    return {"suite": suite_name, "suite_file": suite_file, "jobs": jobs, "executor": executor,
            "fingerprint": fingerprint(machine), "toppbench": {"version": toppbench_version(), "git": git_commit()},
            "plugins": [dict(plugin) for plugin in plugins], "complete": False, "machine": machine}


def write_run_record(directory: FilePath, record: Mapping[str, Any]) -> None:
    """Write ``<directory>/run.json`` at once (a temporary file renamed over it)."""
    file = FilePath(directory) / "run.json"
    temporary = file.with_name(".run.json.tmp")
    temporary.write_text(json.dumps(record, indent=2) + "\n")
    os.replace(temporary, file)


def _has_rows(file: FilePath) -> bool:
    if not file.exists():
        return False
    with file.open("rb") as handle:
        return sum(1 for line in handle if line.strip()) > 1  # more than the header


def _free_name(directory: FilePath, stem: str, tag: str, suffix: str) -> FilePath:
    candidate = directory / f"{stem}.{tag}{suffix}"
    count = 1
    while candidate.exists():
        candidate = directory / f"{stem}.{tag}.{count}{suffix}"
        count += 1
    return candidate


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    changed = [name for name in IDENTITY_FIELDS if old.get(name) != new.get(name)]
    if "packages" in changed:
        old_packages, new_packages = old.get("packages") or {}, new.get("packages") or {}
        names = sorted(n for n in set(old_packages) | set(new_packages) if old_packages.get(n) != new_packages.get(n))
        changed[changed.index("packages")] = "packages (" + ", ".join(names) + ")"
    return ", ".join(changed)


def claim_results_folder(directory: FilePath, record: Mapping[str, Any], stream: TextIO | None = None,
                         keep_complete: bool = False) -> FilePath | None:
    """Make ``directory`` hold only rows this run may resume; write its run.json.

    A run resumes only an interrupted run (run.json's ``complete`` is false) of this machine
    and environment (same fingerprint). Other rows are moved aside with their run.json
    (``results.<old fingerprint>.csv``), and one line says so on ``stream`` (stderr): rows of
    another machine, rows with no run.json saying where they come from, and the rows of a
    complete run, which a new run measures again. ``keep_complete`` (``--rerun``) keeps a
    complete run's rows of this machine: the run replaces only the rows it solves again.

    Returns
    -------
    The file the old rows were moved to, or None when nothing was moved.
    """
    stream = sys.stderr if stream is None else stream
    directory = FilePath(directory)
    results, run_file = directory / "results.csv", directory / "run.json"
    try:
        old = json.loads(run_file.read_text()) if run_file.exists() else {}
    except (OSError, json.JSONDecodeError):
        old = {}
    old = old if isinstance(old, dict) else {}
    old_machine = old.get("machine", {}) if isinstance(old.get("machine"), dict) else {}
    old_print = old.get("fingerprint")
    # A run.json written before completeness was recorded says nothing: taken as complete.
    complete = old.get("complete", True) is not False
    record = dict(record)
    moved = None
    same = old_print == record["fingerprint"]
    if same and (not complete or keep_complete):
        if _has_rows(results):  # resuming: the rows' run began when the first run did
            record["machine"] = {**record["machine"], "date": old_machine.get("date", record["machine"]["date"])}
    elif _has_rows(results):
        tag = old_print[:8] if isinstance(old_print, str) and old_print else UNIDENTIFIED
        moved = _free_name(directory, "results", tag, ".csv")
        os.replace(results, moved)
        if run_file.exists():
            os.replace(run_file, _free_name(directory, "run", tag, ".json"))
        if same:
            why = "of a complete run, which a new run measures again (--rerun replaces only the rows it solves)"
        elif old_print:
            why = (f"measured with another machine or environment "
                   f"({_differences(old_machine, record['machine'])} differ)")
        else:
            why = "not marked with the machine that measured them"
        stream.write(f"toppbench: the rows in {results} were {why}; starting fresh, old rows moved to {moved.name}\n")
        stream.flush()
    write_run_record(directory, record)
    return moved
