"""The package's shape, read from the source: imports only point down, no circles, small units.

robots <- methods <- bench: ``toppbench.robots`` imports nothing else of the package,
``toppbench.methods`` nothing of the benchmark (``toppbench`` outside its two subpackages), and
no module reaches itself through its imports, lazy ones inside functions included
(:mod:`package_tree`). In ``methods/`` no module is over 700 lines and no function over 120.
"""

import ast

import pytest

from package_tree import PACKAGE, circles, describe, import_graph, module_files, repo_path

LAYERS = ("robots", "methods", "bench")
"""The layers from the bottom up; a module may import its own layer and those below it."""
MAX_MODULE_LINES = 700
MAX_FUNCTION_LINES = 120

GRAPH = import_graph()
FILES = module_files()


def layer(module: str) -> str:
    """'robots', 'methods' or 'bench' (the package itself and every other subpackage)."""
    for name in ("robots", "methods"):
        if module == f"{PACKAGE}.{name}" or module.startswith(f"{PACKAGE}.{name}."):
            return name
    return "bench"


def test_the_graph_sees_the_package():
    # The walk finds every layer's modules and their imports, lazy ones too (the graph of an
    # empty or misread tree would pass every test below).
    assert {layer(m) for m in FILES} == set(LAYERS)
    assert f"{PACKAGE}.cli" in FILES and f"{PACKAGE}.methods.base" in FILES and f"{PACKAGE}.robots.problem" in FILES
    assert f"{PACKAGE}.methods.base" in GRAPH[f"{PACKAGE}.api"]
    assert f"{PACKAGE}.problem_file" in GRAPH[f"{PACKAGE}.api"]  # from toppbench import problem_file
    assert f"{PACKAGE}.methods" in GRAPH[f"{PACKAGE}.worker"]  # inside prepare_worker


@pytest.mark.parametrize("name", ["methods", "robots", "bench"])
def test_no_import_circle_within_a_layer(name):
    found = [describe(GRAPH, c) for c in circles(GRAPH) if {layer(m) for m in c} == {name}]
    assert not found, f"import circles in {name}:\n" + "\n".join(found)


def test_no_import_circle_across_layers():
    found = [describe(GRAPH, c) for c in circles(GRAPH) if len({layer(m) for m in c}) > 1]
    assert not found, "import circles across layers:\n" + "\n".join(found)


@pytest.mark.parametrize("name", ["robots", "methods"])
def test_imports_only_point_down(name):
    allowed = set(LAYERS[: LAYERS.index(name) + 1])
    upward = [f"{repo_path(FILES[m])}:{line} imports {target}" for m, targets in GRAPH.items() if layer(m) == name
              for target, line in sorted(targets.items()) if layer(target) not in allowed]
    assert not upward, f"{name} imports from a layer above it:\n" + "\n".join(upward)


METHOD_FILES = sorted(repo_path(f) for m, f in FILES.items() if layer(m) == "methods")


@pytest.mark.parametrize("file", METHOD_FILES)
def test_methods_module_size(file):
    lines = len((FILES[_module(file)]).read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, f"{file}: {lines} lines (at most {MAX_MODULE_LINES})"


@pytest.mark.parametrize("file", METHOD_FILES)
def test_methods_function_size(file):
    tree = ast.parse(FILES[_module(file)].read_text(encoding="utf-8"))
    long = [f"{node.name} (line {node.lineno}): {node.end_lineno - node.lineno + 1} lines"
            for node in ast.walk(tree) if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{file}: functions over {MAX_FUNCTION_LINES} lines: " + "; ".join(sorted(long))


def _module(file: str) -> str:
    return next(m for m, f in FILES.items() if repo_path(f) == file)
