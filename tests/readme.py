"""The code blocks of README.md that tests execute, so the README and the tests cannot drift."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_block(name: str, readme: Path = README) -> str:
    """The fenced code block right after the ``<!-- example: NAME ... -->`` comment."""
    text = readme.read_text(encoding="utf-8")
    match = re.search(r"<!-- example: " + re.escape(name) + r"\b[^>]*-->\s*```[a-z]*\n(.*?)\n```", text, re.S)
    if match is None:
        raise LookupError(f"README.md has no example block {name!r}")
    return match.group(1) + "\n"
