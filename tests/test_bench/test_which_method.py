"""Which method when over several suites: families, figures and the summary of a synthetic table."""

import math

import pandas as pd
import pytest

from toppbench.cli import main
from toppbench.reference import COLUMNS as REFERENCE_COLUMNS
from toppbench.report import labelled
from toppbench.results import COLUMNS
from toppbench.which_method import (
    BASELINE,
    FALLBACK,
    Family,
    method_figures,
    method_table,
    problem_family,
    recommendation,
    summary_lines,
    verified_matrix,
)

STOP = [[0.0, 0.0], [0.5, 0.1], [0.5, 0.1], [1.0, 0.2]]


@pytest.mark.parametrize(("spec", "family"), [
    ({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}}, Family.RIGID),
    ({"robot": {"name": "ur5", "armature": 0.05, "viscous_friction": 0.5}, "path": {}}, Family.DRIVES),
    ({"robot": {"name": "ur5", "viscous_friction": [0.0, 0.3]}, "path": {}}, Family.DRIVES),
    ({"robot": {"name": "ur5", "armature": 0.0, "viscous_friction": 0.0}, "path": {}}, Family.RIGID),
    ({"robot": {"name": "ur5", "velocity_limit": "urdf"}, "path": {}}, Family.VELOCITY_LIMITED),
    ({"robot": {"name": "ur5", "acceleration_limit": [1.0, 2.0]}, "path": {}}, Family.VELOCITY_LIMITED),
    ({"robot": {"name": "ur5"}, "path": {"waypoints": STOP}}, Family.STOPS),
    ({"robot": {"name": "ur5", "viscous_friction": 0.5}, "path": {"waypoints": STOP}}, Family.STOPS),
    ({"robot": {"name": "ur5"}, "path": {"waypoints": [[0.0, 0.0], [0.5, 0.1], [0.0, 0.0]]}}, Family.RIGID),
])
def test_a_problem_belongs_to_one_family(spec, family):
    assert problem_family(spec) is family


def row(problem, method, grid="", status="ok", verified=True, solve_s=1.0, gap=0.0, robot="ur5",
        family="rigid", suite="s"):
    values = {column: None for column in COLUMNS}
    values.update(problem=problem, robot=robot, method=method, grid=grid, repeat=0, status=status,
                  verified=verified, duration=1.0 + gap, gap=gap, solve_s=solve_s,
                  feasible_duration=math.nan, feasible_gap=math.nan)
    return {**values, "family": family, "suite": suite}


@pytest.fixture
def rows():
    """Baseline toppra N=1000 verified on p1…p4 (CPU 1, 2, 4, 8); `fast` verified on p1, p2 (CPU 0.5, 0.5:
    ratios 0.5, 0.25), ok but rejected on p3, error on p4; `exact` verified everywhere at CPU 2 × the
    baseline, gaps 0 except p4 (no reference: NaN), and `said_no` reports failed on a case it verified."""
    out = []
    for k, (problem, cpu) in enumerate(zip(("p1", "p2", "p3", "p4"), (1.0, 2.0, 4.0, 8.0))):
        robot = "ur5" if k < 2 else "panda"
        family = "rigid" if k % 2 == 0 else "drives"
        out.append(row(problem, "toppra", "1000", solve_s=cpu, gap=1e-4 * (k + 1), robot=robot, family=family))
        out.append(row(problem, "exact", solve_s=2 * cpu, gap=math.nan if problem == "p4" else 0.0, robot=robot,
                       family=family))
        fast = {"p1": dict(solve_s=0.5, gap=1e-3), "p2": dict(solve_s=0.5, gap=-3e-3),
                "p3": dict(verified=False, solve_s=0.5, gap=-1e-2), "p4": dict(status="error", verified=False,
                                                                              solve_s=math.nan, gap=math.nan)}
        out.append(row(problem, "fast", "100", robot=robot, family=family, **fast[problem]))
        out.append(row(problem, "said_no", status="failed" if problem == "p1" else "ok", solve_s=1.5 * cpu,
                       gap=5e-4, robot=robot, family=family))
    return labelled(pd.DataFrame(out))


def by_label(rows):
    return {f.label: f for f in method_figures(rows)}


def test_figures_count_verified_gaps_ratios_and_agreement(rows):
    figures = by_label(rows)
    fast = figures["fast N=100"]
    assert (fast.cases, fast.verified, fast.referenced) == (4, 2, 2)
    assert fast.gap_median == pytest.approx(-1e-3) and fast.worst_gap == pytest.approx(-3e-3)
    assert fast.cpu_ratio == pytest.approx(0.375) and fast.ratio_problems == 2  # median of 0.5 and 0.25
    assert (fast.agree, fast.wrong_ok) == (3, 1)  # p3: ok but rejected; p4: error and not verified
    exact = figures["exact"]
    assert (exact.verified, exact.referenced, exact.cpu_ratio, exact.ratio_problems) == (4, 3, 2.0, 4)
    baseline = figures[BASELINE]
    assert baseline.cpu_ratio == 1.0 and baseline.worst_gap == pytest.approx(4e-4)
    said_no = figures["said_no"]
    assert (said_no.verified, said_no.agree, said_no.wrong_ok) == (4, 3, 0)
    assert fast.interval[0] < 0.5 < fast.interval[1]


def test_a_baseline_that_fails_gives_no_ratio_on_that_problem(rows):
    rows = rows.copy()
    rows.loc[(rows["label"] == BASELINE) & (rows["problem"] == "p1"), "verified"] = False
    fast = by_label(rows)["fast N=100"]
    assert fast.ratio_problems == 1 and fast.cpu_ratio == pytest.approx(0.25)
    rows = rows[rows["label"] != BASELINE]
    assert math.isnan(by_label(rows)["fast N=100"].cpu_ratio)


def test_where_toppra_is_unsupported_the_viscous_variant_is_the_baseline(rows):
    rows = rows.copy()
    drives = rows["problem"].isin(["p2", "p4"])
    rows.loc[drives & (rows["label"] == BASELINE), ["status", "verified", "solve_s"]] = ["unsupported", False, math.nan]
    viscous = rows[drives & (rows["label"] == "exact")].assign(method="toppra-viscous", grid="1000", label=FALLBACK,
                                                                solve_s=[4.0, 16.0])
    viscous_p1 = rows[(rows["problem"] == "p1") & (rows["label"] == "exact")].assign(
        method="toppra-viscous", grid="1000", label=FALLBACK, solve_s=100.0)  # p1: toppra itself is the baseline
    rows = pd.concat([rows, viscous, viscous_p1], ignore_index=True)
    fast = by_label(rows)["fast N=100"]  # p1: 0.5 / 1 (toppra), p2: 0.5 / 4 (toppra-viscous)
    assert fast.ratio_problems == 2 and fast.cpu_ratio == pytest.approx((0.5 + 0.125) / 2)
    assert by_label(rows)["exact"].ratio_problems == 4  # p1, p3 over toppra; p2, p4 over toppra-viscous


def test_the_recommendation_is_computed_from_the_figures(rows):
    lines = recommendation(method_figures(rows))
    assert lines[0].startswith("most reliable `toppra N=1000` (4/4)")  # ties at 4/4: the lower CPU ratio
    assert "cheapest verified on ≥ 90 % of the proven feasible: `toppra N=1000`" in lines[1]
    assert "closest to T* among those: `exact`" in lines[2]
    faster = rows.copy()
    faster.loc[faster["label"] == "said_no", "solve_s"] = 0.1
    assert "cheapest verified on ≥ 90 % of the proven feasible: `said_no`" in recommendation(method_figures(faster))[1]


def test_a_problem_no_method_verified_is_left_out_of_the_proven_feasible_share(rows):
    infeasible = [row("p5", label.split(" N=")[0], label.split("N=")[1] if "N=" in label else "",
                      status="infeasible", verified=False, solve_s=0.1, gap=math.nan)
                  for label in sorted(rows["label"].unique())]
    rows = pd.concat([rows, labelled(pd.DataFrame(infeasible))], ignore_index=True)
    figures = by_label(rows)
    assert (figures[BASELINE].cases, figures[BASELINE].verified, figures[BASELINE].proven) == (5, 4, 4)
    assert figures["fast N=100"].proven == 4 and figures[BASELINE].proven_success == 1.0
    # 4/5 = 80 % of all cases, but 4/4 of the proven feasible: still the cheapest reliable one
    assert "proven feasible: `toppra N=1000` (CPU 1 × the baseline, 4/4)" in recommendation(method_figures(rows))[1]
    assert method_table(rows).set_index("method").loc["fast N=100", "of proven feasible"] == "2/4"


def test_the_table_and_the_robot_matrix(rows):
    table = method_table(rows).set_index("method")
    assert table.loc["fast N=100", "verified"] == "2/4" and table.loc["fast N=100", "wrong ok"] == "1"
    assert table.loc["fast N=100", "median gap"] == "-1.0e-03"
    assert table.loc["exact", "CPU / baseline (median)"] == "2"
    matrix = verified_matrix(rows, "robot").set_index("robot")
    assert list(matrix.index) == ["panda", "ur5"]
    assert matrix.loc["ur5", "fast N=100"] == "2/2" and matrix.loc["panda", "fast N=100"] == "0/2"
    renamed = rows["family"].replace({"rigid": "stops", "drives": "velocity-limited"})
    families = verified_matrix(rows.assign(family=renamed), "family")
    assert list(families["family"]) == ["velocity-limited", "stops"]  # Family order, not alphabetical
    assert list(families["fast N=100"]) == ["1/2", "1/2"]
    one = verified_matrix(rows[~((rows["label"] == "exact") & (rows["robot"] == "ur5"))], "robot").set_index("robot")
    assert one.loc["ur5", "exact"] == "–" and one.loc["panda", "exact"] == "2/2"


def test_the_summary_has_a_section_per_family_and_robot(rows):
    text = "\n".join(summary_lines(rows, "toppbench report --which-method x.md", []))
    assert "`toppbench report --which-method x.md`" in text
    for heading in ("### rigid (2 problems)", "### drives (2 problems)", "### panda (2 problems)",
                    "### ur5 (2 problems)"):
        assert heading in text
    assert "velocity-limited" not in text.split("## Per family")[1].split("## Per robot")[0]
    assert "| family rigid | 2 | most reliable" in text


def test_the_report_command_writes_the_summary_of_several_suites(tmp_path, capsys):
    root = tmp_path / "results"
    suites = []
    for name, robot in (("one", "{ name = \"point_mass\" }"),
                        ("two", "{ name = \"point_mass\", viscous_friction = 0.5 }")):
        suite = tmp_path / f"{name}.toml"
        suite.write_text(f'name = "{name}"\n[[problems]]\nname = "{name}-p"\nrobot = {robot}\n'
                         'path = { waypoints = [[-0.5], [0.5]] }\n[[methods]]\nname = "toppra"\ngrids = [1000]\n')
        folder = root / name
        folder.mkdir(parents=True)
        frame = pd.DataFrame([row(f"{name}-p", "toppra", "1000", robot="point_mass")], columns=list(COLUMNS))
        frame.to_csv(folder / "results.csv", index=False)
        suites += ["--suite", str(suite)]
    # references of suite one: confirmed to 1e-6 (spread 1e-7), CPU 2 s
    reference = {column: "" for column in REFERENCE_COLUMNS}
    reference.update(problem="one-p", reference_duration=1.0, confirmed=True, source="switching+casadi",
                     spread=1e-7, cpu_seconds=2.0)
    pd.DataFrame([reference], columns=list(REFERENCE_COLUMNS)).to_csv(root / "one" / "reference.csv", index=False)
    out = tmp_path / "which.md"
    assert main(["report", *suites, "--results", str(root), "--which-method", str(out)]) == 0
    text = out.read_text()
    assert "### rigid (1 problems)" in text and "### drives (1 problems)" in text
    assert "- `one.toml` (1 problems)" in text and "| toppra N=1000 | 2/2 |" in text
    assert (root / "one" / "README.md").is_file() and (root / "two" / "README.md").is_file()
    assert "| `one` | 1/1 | 1 | 1 | 2 | 2 | 2 |" in text and "| `two` | 0/1 | 0 | 0 | – | – | 0 |" in text
    assert "| toppra N=1000 | 2/2 | 34–100 % | 2/2 | +0.0e+00 | +0.0e+00 | 1 |" in text  # one referenced
    capsys.readouterr()
    assert main(["report", "--suite", str(tmp_path / "one.toml"), "--results", str(tmp_path / "none"),
                 "--which-method", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no results for suite one" in err[0]


def test_a_suite_given_twice_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "which.md"
    assert main(["report", "--suite", "quick", "--suite", "quick", "--results", str(tmp_path),
                 "--which-method", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--suite: quick given more than once" in err[0]
    assert not out.exists()
