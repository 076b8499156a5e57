"""Sweep suites get confirmed references like the default suite, so their reports show gaps."""

import math

from toppbench.reference import ReferenceTable
from toppbench.report import with_references, write_report
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite
from toppbench.sweep import sweep_suite


def test_a_tiny_sweep_has_confirmed_references_gaps_and_feasible_gaps(tmp_path):
    name, text, skipped = sweep_suite(["planar_2r"], 1, seed=0)
    file = tmp_path / f"{name}.toml"
    file.write_text(text)
    suite = load_suite(str(file))
    run_suite(suite, tmp_path / "results", jobs=1, only_method="toppra", progress=False)
    directory = tmp_path / "results" / suite.name
    references = ReferenceTable(directory / "reference.csv")
    problem = suite.problems[0].name
    assert references.duration(problem) is not None, references.rows[problem]
    rows = with_references(load_rows(directory / "results.csv"), references)
    assert sorted(rows["grid"]) == ["100", "1000"]
    assert all(math.isfinite(g) for g in rows["gap"])
    assert all(math.isfinite(g) and g >= -1e-3 for g in rows["feasible_gap"])
    report = write_report(suite, tmp_path / "results").read_text()
    assert "1 of 1 problems have a confirmed reference" in report
    assert "## Which method when" in report.split("## Methods")[0]
