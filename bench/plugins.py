"""Plugin modules: extra methods registered when a module is imported (``--plugin``)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path as FilePath
from types import ModuleType


def is_file_spec(spec: str) -> bool:
    """Whether ``spec`` names a Python file (``my_methods.py``, ``dir/x.py``) rather than a module."""
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def import_plugin(spec: str) -> ModuleType:
    """Import a plugin by module name (found on ``sys.path``/``PYTHONPATH``) or by file path.

    A file is imported under its stem as module name, once per process; a relative path is
    taken from the working directory (which the runner's worker processes share).

    Raises
    ------
    ImportError
        One line naming the plugin and why it could not be imported.
    """
    if not is_file_spec(spec):
        try:
            return importlib.import_module(spec)
        except ImportError as error:
            raise ImportError(f"cannot import {spec!r}: {error} (a module name is looked up on PYTHONPATH; "
                              f"or give the path of a .py file)") from None
    file = FilePath(spec).resolve()
    if not file.is_file():
        raise ImportError(f"cannot import {spec!r}: file not found")
    name = file.stem
    loaded = sys.modules.get(name)
    if loaded is not None and FilePath(getattr(loaded, "__file__", "") or "").resolve() == file:
        return loaded
    module_spec = importlib.util.spec_from_file_location(name, file)
    if module_spec is None or module_spec.loader is None:
        raise ImportError(f"cannot import {spec!r}: not a Python file")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except Exception:
        del sys.modules[name]
        raise
    return module
