"""The code blocks of README.md and docs/*.md that tests execute, so the documents and the tests cannot drift."""

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
DOCUMENTS = [README, *sorted(DOCS.glob("*.md"))]
"""Every page of the documentation: the README (the entry point) and the docs pages it links."""


def readme_block(name: str, readme: Path = README) -> str:
    """The fenced code block right after the ``<!-- example: NAME ... -->`` comment of ``readme``."""
    text = readme.read_text(encoding="utf-8")
    match = re.search(r"<!-- example: " + re.escape(name) + r"\b[^>]*-->\s*```[a-z]*\n(.*?)\n```", text, re.S)
    if match is None:
        raise LookupError(f"{readme.name} has no example block {name!r}")
    return match.group(1) + "\n"


def doc_block(name: str, page: str) -> str:
    """The example block ``name`` of ``docs/<page>``."""
    return readme_block(name, DOCS / page)


def doc_text(page: str) -> str:
    return (DOCS / page).read_text(encoding="utf-8")


def shell_commands(block: str) -> list[str]:
    """The commands of a ``sh`` block: one a line, comments and a ``$ `` prompt taken off."""
    commands = []
    for line in block.splitlines():
        line = re.sub(r"\s+#.*$", "", line.strip()).strip()
        if line.startswith("$ "):
            line = line[2:]
        if line and not line.startswith("#"):
            commands.append(line)
    return commands


def fenced_blocks(text: str, language: str) -> list[str]:
    """Every fenced block of ``language`` in ``text``."""
    return [m.group(1) for m in re.finditer(r"^```" + re.escape(language) + r"\n(.*?)\n```", text, re.S | re.M)]
