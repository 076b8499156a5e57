"""The answer fingerprint's comparison: same rows, statuses and verdicts, durations within 1e-12."""

import math

import pytest

from toppbench.experiments import answer_fingerprint
from toppbench.experiments.answer_fingerprint import FIELDS, TOLERANCE, compare, main, relative_difference

ROWS = [("default", "ur5-s0-rigid", "switching-robust", "ok", "True", repr(1.2345678901234567)),
        ("default", "ur5-s0-rigid", "switching", "failed", "False", "nan")]


def _write(path, rows):
    path.write_text("\n".join(",".join(r) for r in [FIELDS, *rows]) + "\n")
    return path


def test_the_same_answers_compare_equal(tmp_path, capsys):
    before, after = _write(tmp_path / "a.csv", ROWS), _write(tmp_path / "b.csv", ROWS)
    assert compare(before, after) == []
    assert main(["--compare", str(before), str(after)]) == 0
    assert "largest relative duration difference 0" in capsys.readouterr().out


@pytest.mark.parametrize("change, expected", [
    (lambda r: [(*r[0][:5], repr(1.2345678901234567 * (1 + 1e-10))), r[1]], "duration"),
    (lambda r: [(*r[0][:3], "failed", *r[0][4:]), r[1]], "status ok -> failed"),
    (lambda r: [(*r[0][:4], "False", r[0][5]), r[1]], "verified True -> False"),
    (lambda r: [r[0]], "only in"),
    (lambda r: [r[0], (*r[1][:5], "1.0")], "duration nan -> 1.0"),
])
def test_a_moved_answer_is_found(tmp_path, capsys, change, expected):
    before, after = _write(tmp_path / "a.csv", ROWS), _write(tmp_path / "b.csv", change(ROWS))
    assert any(expected in line for line in compare(before, after))
    assert main(["--compare", str(before), str(after)]) == 1


def test_last_bits_within_the_tolerance_pass(tmp_path):
    moved = [(*ROWS[0][:5], repr(1.2345678901234567 * (1 + TOLERANCE / 10))), ROWS[1]]
    assert compare(_write(tmp_path / "a.csv", ROWS), _write(tmp_path / "b.csv", moved)) == []


def test_relative_difference():
    assert relative_difference(2.0, 2.0) == 0.0
    assert relative_difference(2.0, 2.2) == pytest.approx(0.1)
    assert relative_difference(math.nan, math.nan) == 0.0
    assert relative_difference(math.nan, 1.0) == math.inf


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["--compare", str(tmp_path / "missing.csv"), str(tmp_path / "missing.csv")]) == 2
    assert main(["--out", str(tmp_path / "x.csv"), "--sweeps", "-1"]) == 2
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    assert main(["--compare", str(tmp_path / "other.csv"), str(tmp_path / "other.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "missing.csv" in err[0] and "--sweeps" in err[1] and "not an answer fingerprint" in err[2]


def test_no_sweep_files_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(answer_fingerprint, "warm_up", lambda method: 0.0)
    assert main(["--out", str(tmp_path / "x.csv"), "--sweeps", "1", "--sweeps-dir", str(tmp_path)]) == 2
    assert "no sweep files" in capsys.readouterr().err
