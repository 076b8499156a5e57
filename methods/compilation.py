"""One-time JIT work in this process: what numba compiled or loaded, and a notice while it compiles.

numba compiles a kernel on its first call with each argument type (or loads it from its on-disk
cache, much faster). Timings must not carry that one-time cost: :func:`kernel_versions` and
:func:`compile_count` let a caller see that a call did such work (and repeat it, as
:func:`toppbench.methods.base.solve_without_jit` does). The first compilation of a toppbench
kernel in a process prints one line on stderr saying so and where the compiled code is cached,
since it takes a while and happens once per install (and after the kernels' source changes).

Nothing here imports numba: it only listens once numba is imported (by the kernels' modules).
"""

from __future__ import annotations

import hashlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path

KERNEL_MODULES = tuple(f"toppbench.methods.phase_plane.kernels.{name}" for name in (
    "table", "rows", "mvc", "hermite", "runge_kutta", "events", "branch", "excess", "singular"))
"""The modules whose compiled kernels :func:`kernel_versions` counts (each kernel in the module
that defines it)."""


@dataclass
class _Compilations:
    """What numba compiled in this process (mutable: one per process)."""

    depth: int = 0  # nesting: a kernel's callees compile inside its compilation
    count: int = 0
    noticed: bool = False
    listening: bool = False


_state = _Compilations()


def compile_count() -> int:
    """Functions numba compiled (outermost compilations) in this process since :func:`listen`."""
    return _state.count


def kernel_versions() -> int:
    """Compiled versions (one per argument types) of toppbench's kernels in this process, compiled
    or loaded from the cache; 0 before the kernels are imported."""
    total = 0
    for name in KERNEL_MODULES:
        module = sys.modules.get(name)
        if module is None:
            continue
        for value in vars(module).values():
            overloads = getattr(value, "overloads", None)
            # Each kernel once: in the module that defines it, not where another imports it.
            if overloads is not None and getattr(getattr(value, "py_func", None), "__module__", None) == name:
                total += len(overloads)
    return total


def _notice(dispatcher) -> None:
    """The one line, on the first compilation of a toppbench kernel in this process."""
    if _state.noticed or not getattr(dispatcher.py_func, "__module__", "").startswith("toppbench."):
        return
    _state.noticed = True
    try:
        where = dispatcher.stats.cache_path
    except AttributeError:  # a kernel without cache=True
        where = None
    place = f"cached in {where}" if where else "not cached"
    print(f"toppbench: compiling the phase-plane engine's numba kernels, once ({place}); this takes a while",
          file=sys.stderr, flush=True)


def listen() -> None:
    """Start counting numba's compilations (idempotent; a no-op while numba is not imported)."""
    if _state.listening or "numba" not in sys.modules:
        return
    from numba.core import event

    class _CompileListener(event.Listener):
        def on_start(self, started) -> None:
            if _state.depth == 0:
                _notice(started.data["dispatcher"])
            _state.depth += 1

        def on_end(self, ended) -> None:
            _state.depth -= 1
            if _state.depth == 0:
                _state.count += 1

    event.register("numba:compile", _CompileListener())
    _state.listening = True


CACHE_STAMP = "kernel-sources.sha256"
"""The file, in each cache folder of the kernels, holding the digest of the sources it was built from."""


def kernel_cache_folders(folder: Path) -> list[Path]:
    """Where numba caches the kernels defined in ``folder``: beside them (``__pycache__``) and, if
    ``NUMBA_CACHE_DIR`` is set, in numba's subfolder of it for ``folder`` (numba's own naming:
    the folder's name and the SHA-1 of its absolute path)."""
    folders = [folder / "__pycache__"]
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir:
        absolute = os.path.abspath(folder)
        digest = hashlib.sha1(absolute.encode()).hexdigest()
        folders.append(Path(user_dir) / f"{os.path.basename(absolute)}_{digest}")
    return folders


def drop_stale_kernel_caches(folder: Path) -> None:
    """Delete numba's cached kernels of ``folder`` built from other sources than its present ones.

    numba keys a cached kernel on its own file's time stamp only, while the kernels call and
    inline kernels of the other modules of the package: after a change to one module, the cached
    callers in the others would silently keep the old code. So every module's cache goes when any
    module's source changes (a digest of them all, kept beside the cache). Without numba: called
    on importing the kernels' package, before any kernel loads. A folder that cannot be written
    is left as it is (numba then caches elsewhere, or not at all).
    """
    digest = hashlib.sha256(b"".join(file.read_bytes() for file in sorted(folder.glob("*.py")))).hexdigest()
    for cache in kernel_cache_folders(folder):
        stamp = cache / CACHE_STAMP
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass  # no stamp yet: built before this guard, or nothing built
        try:
            for file in sorted(cache.glob("*.nb[ic]")):
                file.unlink(missing_ok=True)
            cache.mkdir(parents=True, exist_ok=True)
            stamp.write_text(digest)
        except OSError:
            continue
