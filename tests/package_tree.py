"""The package read from its source files: modules, their imports, import circles.

The folders map to module names by ``pyproject.toml``'s ``[tool.setuptools.package-dir]``
(``bench/`` is ``toppbench``, ``methods/`` is ``toppbench.methods``, ...). Nothing is imported:
the imports come from the syntax tree of every file, those inside functions and under
``if TYPE_CHECKING:`` included, so a lazy import that hides a circle still counts.
"""

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "toppbench"


def package_dirs() -> dict[str, Path]:
    """Package name → its folder, per pyproject.toml, the most nested packages first."""
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    mapping = config["tool"]["setuptools"]["package-dir"]
    return {name: REPO / folder for name, folder in sorted(mapping.items(), key=lambda kv: -kv[0].count("."))}


def module_files() -> dict[str, Path]:
    """Every module of the package → its file (a package's module is its ``__init__.py``).

    A file belongs to the most nested mapped package whose folder holds it, so ``methods/`` is
    not walked twice when the mapped folders nest.
    """
    dirs = package_dirs()
    modules: dict[str, Path] = {}
    for package, folder in dirs.items():
        for file in sorted(folder.rglob("*.py")):
            if "__pycache__" in file.parts:
                continue
            owner = max((f for f in dirs.values() if file.is_relative_to(f)), key=lambda f: len(f.parts))
            if owner != folder:
                continue
            parts = list(file.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join([package, *parts])] = file
    return dict(sorted(modules.items()))


def repo_path(file: Path) -> str:
    """A file's path from the repository root, with '/' (as the docs name it)."""
    return file.relative_to(REPO).as_posix()


@dataclass(frozen=True)
class Import:
    """One import statement's target inside the package."""

    source: str
    target: str
    line: int


def _absolute(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute module of a relative ``from`` import."""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)] if level > 1 else base
    return ".".join([*base, name] if name else base)


def imports_of(module: str, file: Path, modules: dict[str, Path]) -> list[Import]:
    """The package modules that ``module`` imports, anywhere in its file.

    ``from x import y`` counts as an import of ``x.y`` when that is a module, else of ``x``;
    the packages above a target (run as a side effect) are not counted.
    """
    tree = ast.parse(file.read_text(encoding="utf-8"), filename=str(file))
    is_package = file.name == "__init__.py"
    found = []
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(module, is_package, node.level, node.module) if node.level else (node.module or "")
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                targets.append(submodule if submodule in modules else base)
        for target in targets:
            if target == PACKAGE or target.startswith(PACKAGE + "."):
                found.append(Import(module, target, node.lineno))
    return found


def import_graph() -> dict[str, dict[str, int]]:
    """Module → {imported package module: first line of that import}."""
    modules = module_files()
    graph: dict[str, dict[str, int]] = {m: {} for m in modules}
    for module, file in modules.items():
        for edge in imports_of(module, file, modules):
            if edge.target != module and edge.target in modules:
                graph[module].setdefault(edge.target, edge.line)
    return graph


def circles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph[node]):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(components)


def one_cycle(graph: dict[str, dict[str, int]], component: list[str]) -> list[str]:
    """A shortest import cycle through the first module of ``component``: [a, b, ..., a]."""
    start = component[0]
    members = set(component)
    paths = {start: [start]}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for succ in sorted(graph[node]):
            if succ == start:
                return [*paths[node], start]
            if succ in members and succ not in paths:
                paths[succ] = [*paths[node], succ]
                queue.append(succ)
    raise AssertionError(f"no cycle through {start}")  # a strongly connected component always has one


def describe(graph: dict[str, dict[str, int]], component: list[str]) -> str:
    """One circle in words: its modules and one cycle with the line of each import."""
    cycle = one_cycle(graph, component)
    steps = " → ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + f" → {cycle[0]}"
    return f"{len(component)} modules {{{', '.join(component)}}}, e.g. {steps}"
