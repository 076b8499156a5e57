"""Result rows: one tidy row per (problem, method, grid, repeat), appended to a CSV as it lands.

The file is written one flushed (and fsync'ed) line per finished case, so a run that is killed
loses at most the case in flight; :func:`load_rows` repairs a torn last line before reading.
Names are read back as strings (a problem ``"01"`` stays ``"01"``, not 1), so keys match on
resume. A file that is not a results file of this schema is refused, never overwritten.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pandas as pd

from toppbench.folder import FolderError

COLUMNS = (
    "problem",
    "robot",
    "dof",
    "path",
    "variant",
    "method",
    "grid",
    "repeat",
    "status",
    "verified",
    "duration",
    "reference_duration",
    "gap",
    "max_torque_violation",
    "boundary_error",
    "setup_s",
    "solve_s",
    "iterations",
    "switch_count",
    "message",
    "verifier_message",
    "max_velocity_violation",
    "max_acceleration_violation",
    "feasible_duration",
    "feasible_gap",
    "feasible_slowdown",
    "feasible_message",
    "compile_s",
    "case_hash",
    "plugin",
    # What the method's library hands its user (Solution.delivered), judged apart; empty for a
    # method that delivers no trajectory of its own (toppbench.methods.delivered).
    "delivered_verified",
    "delivered_duration",
    "delivered_max_torque_violation",
    "delivered_max_velocity_violation",
    "delivered_max_acceleration_violation",
    "delivered_boundary_error",
    "delivered_message",
)
KEY = ("problem", "method", "grid", "repeat")
# Read as text: names and labels must come back exactly as written.
TEXT_COLUMNS = ("problem", "robot", "path", "variant", "method", "grid", "status", "verified", "message",
                "verifier_message", "feasible_message", "case_hash", "plugin", "delivered_verified",
                "delivered_message")


NUMBER_COLUMNS = tuple(column for column in COLUMNS if column not in TEXT_COLUMNS)

MAX_TEXT = 2000
"""Characters kept of a text cell (the rest is cut, with an ellipsis)."""


def one_line(text: str, limit: int = MAX_TEXT) -> str:
    """``text`` as one printable line: every character that is not printable (line and
    paragraph breaks, carriage returns, tabs, NUL, other control characters) written as its
    Python escape (``\\r``, ``\\x00``, ``\\u2028``), at most ``limit`` characters.

    Idempotent, so a row's text is written and read back as the same string: each row is one
    line of the file (the torn-line repair relies on it), and quotes and commas are quoted by
    the CSV writer.
    """
    line = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _cell(value: Any, column: str) -> str:
    """The CSV text of one cell of ``column``, one way for appended and rewritten rows alike.

    Raises
    ------
    ValueError
        A value the column cannot hold (text or a list in a number column, a list anywhere):
        a bad row is refused, never written in a form that cannot be read back.
    """
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "True" if value else "False"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        return repr(number) if math.isfinite(number) else ""
    if isinstance(value, str) and column in TEXT_COLUMNS:
        return one_line(value)
    raise ValueError(f"results row: {column}: expected {'text' if column in TEXT_COLUMNS else 'a number'}, "
                     f"got {type(value).__name__} {one_line(repr(value), 60)}")


def _line(row: Mapping[str, Any]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer).writerow([_cell(row.get(column), column) for column in COLUMNS])
    return buffer.getvalue()


def check_table(file: FilePath, columns: tuple[str, ...], older: bool = False) -> None:
    """Raise :class:`FolderError` unless ``file`` is a CSV with exactly ``columns``.

    The header must be the current one — or, with ``older``, the first columns of it (a file an
    earlier version wrote before columns were appended; :func:`_upgrade_schema` completes it) —
    and every complete line must have one field per column of its header (a torn last line,
    without its newline, is left to :func:`repair`).
    """
    file = FilePath(file)
    if not file.exists() or file.stat().st_size == 0:
        return
    advice = f"move it away (e.g. mv {file} {file}.old) and run again"
    try:
        text = file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise FolderError(f"{file}: not a toppbench CSV file (not UTF-8 text at byte {error.start}); "
                          f"{advice}") from None
    complete = text[: text.rfind("\n") + 1] if "\n" in text else text
    reader = csv.reader(io.StringIO(complete))
    header = tuple(next(reader, ()))
    if older and 0 < len(header) < len(columns) and header == columns[: len(header)]:
        columns = header
    if header != columns:
        raise FolderError(f"{file}: its header is not the current schema ({len(header)} columns, expected "
                          f"{len(columns)}: {', '.join(columns)}); {advice}")
    for fields in reader:
        if len(fields) != len(columns):
            raise FolderError(f"{file}: line {reader.line_num} has {len(fields)} fields, expected {len(columns)}; "
                              f"{advice}")


def check_numbers(file: FilePath, columns: Iterable[str]) -> None:
    """Raise :class:`FolderError` (one line, naming the line and column) unless every complete
    row of the CSV ``file`` holds a number, or nothing, in each of ``columns``."""
    file = FilePath(file)
    if not file.exists() or file.stat().st_size == 0:
        return
    text = file.read_bytes().decode("utf-8", errors="replace")
    reader = csv.DictReader(io.StringIO(text[: text.rfind("\n") + 1]))
    wanted = [column for column in columns if column in (reader.fieldnames or ())]
    for row in reader:
        for column in wanted:
            value = row[column]
            try:
                float(value) if value != "" else None
            except ValueError:
                raise FolderError(f"{file}: line {reader.line_num}: {column} is not a number "
                                  f"({one_line(value, 60)!r}); move it away (e.g. mv {file} {file}.old) "
                                  "and run again") from None


def repair(file: FilePath) -> int:
    """Cut a torn last line (no trailing newline) off ``file``; returns the bytes removed."""
    if not file.exists():
        return 0
    data = file.read_bytes()
    if not data or data.endswith(b"\n"):
        return 0
    cut = data.rfind(b"\n") + 1
    with file.open("r+b") as handle:
        handle.truncate(cut)
    return len(data) - cut


def load_rows(file: FilePath) -> pd.DataFrame:
    """All complete rows of a results CSV (empty frame with the schema if there is none).

    Raises
    ------
    FolderError
        The file is not a results file of the current schema (it is left as it is).
    """
    file = FilePath(file)
    check_table(file, COLUMNS, older=True)
    repair(file)
    if not file.exists() or file.stat().st_size == 0:
        return pd.DataFrame(columns=list(COLUMNS))
    try:
        frame = pd.read_csv(file, dtype={c: str for c in TEXT_COLUMNS}, keep_default_na=False,
                            na_values={c: [""] for c in COLUMNS if c not in TEXT_COLUMNS})
        frame["repeat"] = frame["repeat"].astype(int)
    except (ValueError, TypeError) as error:  # a number column holding text
        raise FolderError(f"{file}: not a readable results file ({error}); move it away "
                          f"(e.g. mv {file} {file}.old) and run again") from None
    for column in NUMBER_COLUMNS:
        if column in frame.columns and not pd.api.types.is_numeric_dtype(frame[column]):
            numbers_read = pd.to_numeric(frame[column], errors="coerce")
            bad = numbers_read.isna() & frame[column].notna()
            if bad.any():
                line = int(np.argmax(bad.to_numpy())) + 2
                raise FolderError(f"{file}: line {line}: {column} is not a number "
                                  f"({one_line(str(frame[column][bad].iloc[0]), 60)!r}); move it away "
                                  f"(e.g. mv {file} {file}.old) and run again")
            frame[column] = numbers_read.astype(float)
    frame = _with_all_columns(frame)
    frame["verified"] = frame["verified"] == "True"
    return frame


def _with_all_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """A frame read from a file written before columns were appended to the schema: the missing
    columns empty, in schema order."""
    missing = [column for column in COLUMNS if column not in frame.columns]
    if not missing:
        return frame
    return frame.assign(**{column: "" if column in TEXT_COLUMNS else float("nan") for column in missing})[list(COLUMNS)]


def _upgrade_schema(file: FilePath) -> None:
    """Rewrite a results file whose header lacks appended columns, so new rows line up."""
    with file.open(newline="") as handle:
        header = next(csv.reader(handle), None)
    if header is None or tuple(header) == COLUMNS:
        return
    frame = load_rows(file)
    temporary = file.with_suffix(".tmp")
    with temporary.open("w", newline="") as handle:
        _write_frame(handle, frame)
    os.replace(temporary, file)


def _write_frame(handle, frame: pd.DataFrame) -> None:
    """The header and every row of ``frame``, each written as :meth:`ResultsFile.append` writes it."""
    csv.writer(handle).writerow(COLUMNS)
    for row in frame.to_dict("records"):
        handle.write(_line({column: (None if _missing(value) else value) for column, value in row.items()}))


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def row_key(row: Mapping[str, Any]) -> tuple[str, str, str, int]:
    grid = row.get("grid")
    grid = "" if grid is None or (isinstance(grid, float) and math.isnan(grid)) else str(grid)
    if grid.endswith(".0"):
        grid = grid[:-2]
    return (str(row["problem"]), str(row["method"]), grid, int(row["repeat"]))


class ResultsFile:
    """Appends rows to ``file``; knows which case keys are already there."""

    def __init__(self, file: FilePath) -> None:
        self.file = FilePath(file)
        self.file.parent.mkdir(parents=True, exist_ok=True)
        check_table(self.file, COLUMNS, older=True)
        repair(self.file)
        if not self.file.exists() or self.file.stat().st_size == 0:
            with self.file.open("w", newline="") as handle:
                csv.writer(handle).writerow(COLUMNS)
        _upgrade_schema(self.file)
        self.keys = {row_key(row) for _, row in load_rows(self.file).iterrows()}

    def has(self, key: tuple[str, str, str, int]) -> bool:
        return key in self.keys

    def drop(self, keys: Iterable[tuple[str, str, str, int]]) -> int:
        """Remove the rows with these keys (for --rerun); returns how many went."""
        keys = set(keys)
        frame = load_rows(self.file)
        if frame.empty:
            return 0
        keep = [row_key(row) not in keys for _, row in frame.iterrows()]
        removed = len(frame) - sum(keep)
        if removed:
            self._rewrite(frame[keep])
            self.keys -= keys
        return removed

    def reorder(self, order: Iterable[tuple[str, str, str, int]]) -> None:
        """Rewrite the file with its rows in ``order`` (rows not listed keep their place at the end).

        Reads the rows on disk, so call it while holding the folder's lock
        (:func:`toppbench.folder.locked_folder`): no other writer can append in between.
        """
        frame = load_rows(self.file)
        if frame.empty:
            return
        rank = {key: i for i, key in enumerate(order)}
        keys = [row_key(row) for _, row in frame.iterrows()]
        frame = frame.assign(_rank=[rank.get(k, len(rank) + i) for i, k in enumerate(keys)]).sort_values(
            "_rank", kind="stable")
        self._rewrite(frame.drop(columns="_rank"))

    def _rewrite(self, frame: pd.DataFrame) -> None:
        """Replace the file by ``frame`` at once: a temporary file in the same folder, synced, then
        renamed over it, so a kill at any moment leaves either the old or the new file."""
        descriptor, temporary = tempfile.mkstemp(dir=self.file.parent, prefix=f".{self.file.name}.", suffix=".tmp")
        try:
            with os.fdopen(descriptor, "w", newline="") as handle:
                _write_frame(handle, frame)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temporary, self.file)
        except BaseException:
            FilePath(temporary).unlink(missing_ok=True)
            raise

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` as one line, flushed and synced.

        Raises
        ------
        ValueError
            Before writing anything, for a value its column cannot hold (see :func:`_cell`).
        """
        line = _line(row)
        with self.file.open("a", newline="") as handle:
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())
        self.keys.add(row_key(row))
