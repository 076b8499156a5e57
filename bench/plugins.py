"""Plugin modules: extra methods registered when a module is imported (``--plugin``).

A plugin file is imported under a private module name (``toppbench_plugin_<stem>_<hash>``,
from its content's SHA-256), never under its own stem and without touching ``sys.path``: a
file named ``toppra.py`` must not shadow the ``toppra`` package. Every imported plugin is
remembered (:func:`loaded_plugins`) with the SHA-256 of its file and the methods it registered,
so run.json and each row it produced can say which code made them.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from types import ModuleType

MODULE_PREFIX = "toppbench_plugin_"
MAX_PLUGIN_BYTES = 10_000_000
"""Largest plugin file read (to hash it): a plugin is source code."""


@dataclass(frozen=True)
class Plugin:
    """An imported plugin: as named (a module name, or a file's name without its folder), the
    SHA-256 of its source file ('' when it has none) and the methods it registered."""

    name: str
    sha256: str
    methods: tuple[str, ...]

    @property
    def label(self) -> str:
        """``name@<first 16 hex digits of the hash>``: what a row records."""
        return f"{self.name}@{self.sha256[:16]}" if self.sha256 else self.name

    def record(self) -> dict[str, object]:
        """The plugin as run.json lists it."""
        return {"plugin": self.name, "sha256": self.sha256, "methods": list(self.methods)}


_LOADED: dict[str, Plugin] = {}
"""Imported plugins by module name."""


def is_file_spec(spec: str) -> bool:
    """Whether ``spec`` names a Python file (``my_methods.py``, ``dir/x.py``) rather than a module."""
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def _file_hash(file: FilePath) -> str:
    with file.open("rb") as handle:
        data = handle.read(MAX_PLUGIN_BYTES + 1)
    if len(data) > MAX_PLUGIN_BYTES:
        raise ImportError(f"{file.name}: larger than {MAX_PLUGIN_BYTES} bytes, not a plugin source file")
    return hashlib.sha256(data).hexdigest()


def _remember(module: ModuleType, name: str, sha256: str) -> Plugin:
    from toppbench.methods.base import REGISTRY

    methods = tuple(sorted(n for n, factory in REGISTRY.items()
                           if getattr(factory, "__module__", None) == module.__name__))
    plugin = Plugin(name, sha256, methods)
    _LOADED[module.__name__] = plugin
    return plugin


def import_plugin(spec: str) -> ModuleType:
    """Import a plugin by module name (found on ``sys.path``/``PYTHONPATH``) or by file path.

    A file is imported once per process per content, under a private module name; a relative
    path is taken from the working directory (which the runner's worker processes share).

    Raises
    ------
    ImportError
        One line naming the plugin and why it could not be imported.
    toppbench.methods.base.RegistrationError
        The plugin registers a method under an invalid or taken name.
    """
    import toppbench.methods  # noqa: F401  (built-in names are taken before any plugin registers)

    if not is_file_spec(spec):
        try:
            module = importlib.import_module(spec)
        except ImportError as error:
            raise ImportError(f"cannot import {spec!r}: {error} (a module name is looked up on PYTHONPATH; "
                              f"or give the path of a .py file)") from None
        source = FilePath(getattr(module, "__file__", "") or "")
        _remember(module, spec, _file_hash(source) if source.is_file() else "")
        return module
    file = FilePath(spec).resolve()
    if not file.is_file():
        raise ImportError(f"cannot import {spec!r}: file not found")
    sha256 = _file_hash(file)
    for module in list(sys.modules.values()):  # imported already, by module name (PYTHONPATH)
        path = getattr(module, "__file__", None)
        if isinstance(path, str) and path.endswith(file.name) and FilePath(path).resolve() == file:
            _remember(module, file.name, sha256)
            return module
    name = MODULE_PREFIX + re.sub(r"\W", "_", file.stem) + "_" + sha256[:12]
    loaded = sys.modules.get(name)
    if loaded is not None:  # the same source (wherever it lies) is imported once
        _remember(loaded, file.name, sha256)
        return loaded
    module_spec = importlib.util.spec_from_file_location(name, file)
    if module_spec is None or module_spec.loader is None:
        raise ImportError(f"cannot import {spec!r}: not a Python file")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    _remember(module, file.name, sha256)
    return module


def imported(specs: Sequence[str]) -> list[Plugin]:
    """The plugins named by ``specs`` (module names or files), imported if they are not yet, in
    the order given, each once.

    Raises
    ------
    ImportError, toppbench.methods.base.RegistrationError
        As :func:`import_plugin`.
    """
    modules = dict.fromkeys(import_plugin(spec).__name__ for spec in specs)
    return [_LOADED[name] for name in modules]


def loaded_plugins() -> list[Plugin]:
    """Every plugin imported in this process, by name."""
    return sorted(_LOADED.values(), key=lambda plugin: (plugin.name, plugin.sha256))


def plugin_of(method: str) -> Plugin | None:
    """The imported plugin that registered ``method``; None for a built-in (or unknown) method."""
    from toppbench.methods.base import REGISTRY

    factory = REGISTRY.get(method)
    return None if factory is None else _LOADED.get(getattr(factory, "__module__", ""))
