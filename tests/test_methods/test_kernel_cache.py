"""The kernels' numba cache is dropped when any kernel module's source changes (numba itself looks
at the defining file only, while kernels call kernels of the other modules)."""

from __future__ import annotations

import os
from pathlib import Path

from toppbench.methods.compilation import CACHE_STAMP, drop_stale_kernel_caches, kernel_cache_folders


def _package(tmp_path: Path) -> tuple[Path, Path]:
    folder = tmp_path / "kernels"
    (folder / "__pycache__").mkdir(parents=True)
    (folder / "callee.py").write_text("def f():\n    return 1\n")
    (folder / "caller.py").write_text("def g():\n    return 2\n")
    return folder, folder / "__pycache__"


def _cached(cache: Path) -> list[str]:
    return sorted(file.name for file in cache.glob("*.nb[ic]"))


def test_a_change_to_one_module_drops_every_modules_cache(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    folder, cache = _package(tmp_path)
    drop_stale_kernel_caches(folder)  # first use: the stamp of these sources
    for name in ("caller.g-1.py311.nbi", "caller.g-1.py311.1.nbc", "callee.f-1.py311.nbi"):
        (cache / name).write_bytes(b"compiled")
    drop_stale_kernel_caches(folder)
    assert _cached(cache) == ["callee.f-1.py311.nbi", "caller.g-1.py311.1.nbc", "caller.g-1.py311.nbi"]
    (folder / "callee.py").write_text("def f():\n    return 3\n")  # the caller's file is unchanged
    drop_stale_kernel_caches(folder)
    assert _cached(cache) == []
    assert (cache / CACHE_STAMP).is_file()


def test_a_cache_without_a_stamp_is_dropped(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    folder, cache = _package(tmp_path)
    (cache / "caller.g-1.py311.nbi").write_bytes(b"compiled")  # built before the guard existed
    (cache / "caller.cpython-311.pyc").write_bytes(b"bytecode")
    drop_stale_kernel_caches(folder)
    assert _cached(cache) == []
    assert (cache / "caller.cpython-311.pyc").is_file()  # Python's own bytecode is not numba's


def test_numba_cache_dir_is_guarded_too(tmp_path, monkeypatch):
    folder, _ = _package(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "user-cache"))
    drop_stale_kernel_caches(folder)
    user = kernel_cache_folders(folder)[1]
    assert user.parent == tmp_path / "user-cache" and user.name.startswith("kernels_")
    (user / "caller.g-1.py311.nbi").write_bytes(b"compiled")
    (folder / "caller.py").write_text("def g():\n    return 4\n")
    drop_stale_kernel_caches(folder)
    assert _cached(user) == []


def test_the_installed_kernels_carry_a_stamp_of_their_sources():
    """Importing the kernels' package ran the guard: its cache folder holds the stamp (or the
    package folder is not writable, where numba caches elsewhere)."""
    import toppbench.methods.phase_plane.kernels as kernels

    folder = Path(kernels.__file__).parent
    cache = folder / "__pycache__"
    if cache.is_dir() and os.access(cache, os.W_OK):
        assert (cache / CACHE_STAMP).is_file()
