"""README.md and docs/: an entry point that stays short, links that resolve, commands the CLI accepts,
a module list that is the tree.

The examples the documents show are run elsewhere: the README's quick start from an installed
wheel (tests/test_package.py), docs/api.md's examples by tests/test_bench/test_api.py.
"""

import importlib.util
import re
import shlex

import pytest

from package_tree import module_files, package_dirs, repo_path
from readme import DOCS, DOCUMENTS, README, doc_block, fenced_blocks, readme_block, shell_commands
from toppbench.cli import build_parser

MAX_README_LINES = 250
MAX_QUICK_START_LINES = 20
MAX_PARAGRAPH_WORDS = 100


def _paragraphs(text: str) -> list[str]:
    """The prose paragraphs of a markdown text: no code blocks, tables, headings or comments."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    paragraphs = []
    for chunk in re.split(r"\n\s*\n|\n(?=- )", text):  # a list item is a paragraph of its own
        lines = [line for line in chunk.splitlines()
                 if line.strip() and not line.lstrip().startswith(("|", "#", "<!--"))]
        if lines:
            paragraphs.append(" ".join(lines))
    return paragraphs


def test_the_readme_is_an_entry_point():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= MAX_README_LINES
    long = [p[:60] for p in _paragraphs(text) if len(p.split()) > MAX_PARAGRAPH_WORDS]
    assert not long, f"README paragraphs over {MAX_PARAGRAPH_WORDS} words: {long}"
    # It opens with the quick start: the first section, its two blocks short.
    assert re.findall(r"^## (.*)$", text, re.M)[0] == "Quick start"
    lines = readme_block("quickstart") + readme_block("quickstart-api")
    assert len(lines.splitlines()) <= MAX_QUICK_START_LINES
    # ... and links every docs page.
    for page in sorted(DOCS.glob("*.md")):
        assert f"](docs/{page.name}" in text, f"README does not link docs/{page.name}"


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_every_relative_link_resolves(document):
    text = re.sub(r"^```.*?^```", "", document.read_text(encoding="utf-8"), flags=re.S | re.M)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):
            continue  # https: and the like
        path, _, anchor = target.partition("#")
        file = (document.parent / path).resolve() if path else document
        assert file.exists(), f"{document.name}: link {target} to a missing file"
        if anchor and file.suffix == ".md":
            headings = re.findall(r"^#+ (.*)$", file.read_text(encoding="utf-8"), re.M)
            assert anchor in {_slug(h) for h in headings}, f"{document.name}: link {target}: no such heading"


def _toppbench_commands(document) -> list[str]:
    """Every concrete ``toppbench ...`` command of a document: in its ``sh`` blocks, and inline."""
    text = document.read_text(encoding="utf-8")
    commands = []
    for block in fenced_blocks(text, "sh"):
        for line in shell_commands(block):
            for part in re.split(r"&&|;", line):
                words = [w for w in part.strip().split() if not re.match(r"^[A-Z_]+=", w)]  # PYTHONPATH=. ...
                if words and words[0] == "toppbench":
                    commands.append(" ".join(words))
    prose = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    for span in re.findall(r"`(toppbench [^`]+)`", prose.replace("\n", " ")):
        if not re.search(r"[\[\]…|<>]|\.\.\.", span):  # a synopsis with placeholders, not a command
            commands.append(span.split(" && ")[0])
    return commands


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_every_command_shown_is_one_the_cli_accepts(document):
    parser = build_parser()
    for command in _toppbench_commands(document):
        try:
            parser.parse_args(shlex.split(command)[1:])
        except SystemExit as stop:
            assert stop.code == 0, f"{document.name}: `{command}` is refused by the CLI"


def test_the_documents_show_commands():
    # The check above is not vacuous: the pages that hold commands are read.
    counts = {document.name: len(_toppbench_commands(document)) for document in DOCUMENTS}
    for name in ("README.md", "cli.md", "benchmark.md", "measurements.md", "api.md"):
        assert counts[name] > 0, counts


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.name)
def test_every_python_module_shown_exists(document):
    text = document.read_text(encoding="utf-8").replace("\n", " ")
    for module in re.findall(r"python -m (toppbench[\w.]*)", text):
        assert importlib.util.find_spec(module) is not None, f"{document.name}: no module {module}"


def _subcommands(parser) -> dict:
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return dict(action.choices)


def test_the_cli_synopsis_is_the_parser():
    """docs/cli.md's synopsis names every subcommand and every option, and no other."""
    documented: dict[str, set[str]] = {}
    command = None
    for line in doc_block("synopsis", "cli.md").splitlines():
        line = line.split("  #")[0]
        match = re.match(r"toppbench (\w+)", line)
        if match:
            command = match.group(1)
        elif not line.startswith(" "):
            command = None  # toppbench --version
        if command:
            documented.setdefault(command, set()).update(re.findall(r"(--[a-z][a-z-]*)", line))
    subcommands = _subcommands(build_parser())
    assert sorted(documented) == sorted(subcommands)
    for name, parser in subcommands.items():
        parser.format_help()  # a subcommand's options are added when it is first used
        options = {o for a in parser._actions for o in a.option_strings if o.startswith("--") and o != "--help"}
        assert documented[name] == options, f"toppbench {name}: documented {sorted(documented[name])}, " \
                                            f"parser {sorted(options)}"


ARCHITECTURE = DOCS / "architecture.md"
"""The module-by-module page: every module of the package named by its path from the repository
root (``bench/runner.py``). The README's Architecture section stays short and links it."""


def _named_modules() -> set[str]:
    folders = sorted(repo_path(folder) for folder in package_dirs().values())
    pattern = r"`((?:" + "|".join(re.escape(f) for f in folders) + r")/[\w/]*\.py)`"
    return set(re.findall(pattern, ARCHITECTURE.read_text(encoding="utf-8")))


def _modules_in_the_tree() -> set[str]:
    return {repo_path(file) for file in module_files().values()}


def test_the_architecture_page_names_every_module():
    missing = sorted(_modules_in_the_tree() - _named_modules())
    assert not missing, f"docs/architecture.md does not name: {', '.join(missing)}"


def test_every_module_the_architecture_page_names_exists():
    named = _named_modules()
    assert {"bench/runner.py", "methods/base.py", "robots/problem.py"} <= named  # the page is read
    gone = sorted(named - _modules_in_the_tree())
    assert not gone, f"docs/architecture.md names modules that do not exist: {', '.join(gone)}"


def test_the_readme_architecture_section_links_the_module_list():
    text = README.read_text(encoding="utf-8")
    section = re.search(r"^## Architecture\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert section is not None, "README.md has no Architecture section"
    for folder in sorted(repo_path(f) for f in package_dirs().values()):
        assert f"`{folder}/`" in section.group(1), f"README's Architecture section does not name {folder}/"
    assert "](docs/architecture.md)" in section.group(1)
