"""The report's summary, computed from a small synthetic results table."""

import math

import pandas as pd
import pytest

from toppbench.report import (
    FailureKind,
    Feature,
    aggregate,
    common_medians,
    failure_kind,
    failure_sections,
    which_method_when,
)
from toppbench.results import COLUMNS

PROBLEMS = ("p1", "p2", "p3", "p4")


def row(problem, method, grid="", status="ok", verified=True, solve_s=1.0, gap=0.0, feasible_gap=None,
        verifier_message=""):
    duration = 1.0 + gap
    feasible = duration if verified else (None if feasible_gap is None else 1.0 + feasible_gap)
    values = {column: None for column in COLUMNS}
    values.update(problem=problem, method=method, grid=grid, repeat=0, status=status, verified=verified,
                  duration=duration, reference_duration=1.0, gap=gap, solve_s=solve_s,
                  max_torque_violation=0.0 if verified else 0.05, message="", verifier_message=verifier_message,
                  feasible_duration=math.nan if feasible is None else feasible,
                  feasible_gap=math.nan if feasible is None else feasible - 1.0,
                  feasible_slowdown=math.nan if feasible is None else feasible / duration, feasible_message="")
    return values


@pytest.fixture
def rows():
    out = []
    for k, p in enumerate(PROBLEMS):
        out.append(row(p, "exact", solve_s=1.0 + k, gap=1e-9))
        out.append(row(p, "fast", grid="1000", solve_s=0.1, gap=1e-3))
        out.append(row(p, "coarse", grid="100", verified=False, solve_s=0.01, gap=-1e-2, feasible_gap=2e-2,
                       verifier_message="torque violation 0.05 > 0.001"))
        if p == "p4":
            out.append(row(p, "picky", grid="1000", status="unsupported", verified=False, solve_s=None, gap=math.nan))
        else:
            out.append(row(p, "picky", grid="1000", solve_s=0.05, gap=2e-3))
        if p in ("p1", "p2"):
            out.append(row(p, "flaky", status="error", verified=False, solve_s=None, gap=math.nan,
                           verifier_message="no profile"))
        else:
            out.append(row(p, "flaky", solve_s=0.2, gap=1e-8))
    return pd.DataFrame(out, columns=list(COLUMNS))


FEATURES = {"p1": frozenset({Feature.VISCOUS_FRICTION}), "p2": frozenset(), "p3": frozenset(), "p4": frozenset()}


def test_summary_names_the_fastest_the_most_accurate_and_the_most_robust(rows):
    lines = which_method_when(rows, timeout=100.0, features=FEATURES)
    text = "\n".join(lines)
    # fast (0.1 s, 4/4) beats exact (median 2.5 s, 4/4); picky (0.05 s) is verified on 3/4 only.
    assert "**Fastest verified**: `fast N=1000`, median 0.1 s solve CPU over its 4 verified cases" in text
    # Most accurate among methods verified on ≥ 50 %: exact (1e-9) and flaky (1e-8, 2/4).
    assert "**Most accurate**: `exact`, median |gap| 1e-09" in text
    assert "**Most robust**: `fast N=1000`, verified on 4 of 4 cases" in text  # ties broken by CPU
    assert "**Shortest runnable motion**: `exact`, median feasible gap 1e-09" in text
    # coarse is never verified, yet slowed 2 % it runs: the cheapest runnable answer (p3 only, like all).
    assert ("**Cheapest runnable motion**: `coarse N=100`, median 0.01 s solve CPU; slowed until accepted it is 0.02"
            in text)
    assert ("**With viscous friction** (1 problem): verified by `exact` 1/1, `fast N=1000` 1/1, `picky N=1000` 1/1"
            in text)


def test_cpu_over_solved_cases_stands_beside_the_timeout_charged_ranking(rows):
    table = aggregate(rows, timeout=100.0).set_index("method")
    assert table.loc["flaky", "solve CPU s, solved: median"] == "0.2"
    assert table.loc["picky N=1000", "solve CPU s, solved: median"] == "0.05"
    # Charged the timeout for its two failures, flaky ranks far behind fast.
    assert float(table.loc["flaky", "timeout-charged s.g.m. (best = 1)"]) > 10.0
    assert table.loc["coarse N=100", "feasible answers"] == "4/4"
    assert table.loc["coarse N=100", "median feasible gap"] == "0.02"


def test_medians_are_over_the_problems_every_compared_method_solved(rows):
    table, solved, solved_by, feasible, feasible_by = common_medians(rows)
    assert solved_by == ["exact", "fast N=1000", "flaky", "picky N=1000"]  # coarse is verified on none
    assert solved == ["p3"]  # flaky misses p1, p2; picky p4
    assert feasible_by == ["coarse N=100", "exact", "fast N=1000", "flaky", "picky N=1000"]
    assert feasible == ["p3"]
    exact = table.set_index("method").loc["exact"]
    assert exact["median solve CPU s (1 solved by all)"] == "3"  # p3 only, not the median 2.5 over all four


def test_failures_are_grouped_unexpected_first(rows):
    assert failure_kind("unsupported", "1000", "no profile")[0] is FailureKind.EXPECTED
    assert failure_kind("ok", "100", "torque violation 0.05 > 0.001")[0] is FailureKind.EXPECTED
    assert failure_kind("ok", "", "torque violation 0.05 > 0.001")[0] is FailureKind.UNEXPECTED
    assert failure_kind("ok", "100", "boundary speed error 0.1 > 1e-06")[0] is FailureKind.UNEXPECTED
    text = "\n".join(failure_sections(rows))
    assert text.index("### Unexpected (2)") < text.index("### Expected (5)")
    unexpected = text[: text.index("### Expected")]
    assert unexpected.count("| flaky |") == 2 and "coarse" not in unexpected
    assert "| coarse | 100 | violation between gridpoints | 4 |" in text
    assert "| picky | 1000 | unsupported by the method | 1 |" in text
