"""Figures come from stored results: the runner stores each case's profile, ``plot`` solves nothing."""

from pathlib import Path

import numpy as np
import pytest

from toppbench.case import problem_of
from toppbench.cli import main
from toppbench.methods import base
from toppbench.methods.solution import PhaseProfile, SmoothPhaseProfile
from toppbench.plots import PlotError, write_plots
from toppbench.profile_store import load_case_profile, profile_file
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite
from toppbench.verify import verify

SUITE = """name = "figures"
timeout = 120
[[problems]]
name = "swing"
robot = { name = "pendulum" }
path = { waypoints = [[-1.0], [1.0]] }
[[problems]]
name = "arm"
robot = { name = "planar_2r", velocity_limit = [4.0, 4.0] }
path = { waypoints = [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]] }
[[methods]]
name = "switching-robust"
[[methods]]
name = "toppra"
grids = [40]
"""


def problem_of_row(suite, name):
    entry = next(p for p in suite.problems if p.name == name)
    return problem_of({"problem": entry.name, "spec": entry.spec, "base_dir": entry.base_dir})


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    file = root / "figures.toml"
    file.write_text(SUITE)
    suite = load_suite(str(file))
    run_suite(suite, root / "results", jobs=1, progress=False, compute_references=False)
    return suite, root / "results"


def test_runner_stores_each_profile_of_its_row(stored):
    suite, results = stored
    directory = results / suite.name
    rows = load_rows(directory / "results.csv")
    assert len(rows) == 4
    for row in rows.itertuples(index=False):
        loaded = load_case_profile(directory, row.problem, row.method, row.grid)
        assert loaded is not None, (row.problem, row.method)
        profile, points = loaded
        kind = SmoothPhaseProfile if isinstance(profile, SmoothPhaseProfile) else PhaseProfile
        with np.load(profile_file(directory, row.problem, row.method, row.grid)) as data:
            thinned = int(data["knot_count"]) > profile.s.size
        # The stored profile gives back the row's duration: exactly (same knots, same time law),
        # or, thinned from a long adaptive profile, to drawing accuracy.
        assert profile.time_law().duration == pytest.approx(row.duration, rel=1e-5 if thinned else 1e-12), kind
        if thinned:
            assert verify(problem_of_row(suite, row.problem), profile).max_torque_violation < 5e-3
        assert points.ndim == 2 and points.shape[1] == 2
    assert "profile_arrays" not in rows.columns
    assert np.isfinite(rows["feasible_duration"]).all()
    accepted = rows[rows["verified"]]
    assert (accepted["feasible_duration"] == accepted["duration"]).all()
    assert (rows["feasible_duration"] >= rows["duration"] * (1 - 1e-12)).all()


def test_plot_calls_no_method(stored, monkeypatch):
    suite, results = stored
    calls = []
    for name, factory in list(base.REGISTRY.items()):
        def counting(factory=factory, name=name):
            method = factory()
            solve = method.solve

            def counted(problem, options):
                calls.append(name)
                return solve(problem, options)

            method.solve = counted
            return method
        monkeypatch.setitem(base.REGISTRY, name, counting)
    files = write_plots(suite, results, problems=["arm", "swing"])
    assert calls == []
    names = sorted(f.name for f in files)
    assert names == sorted(["phase_plane_arm.png", "joints_arm.png", "phase_plane_swing.png", "joints_swing.png",
                            "accuracy_vs_cost.png", "performance_profile.png", "convergence.png"])
    for file in files:
        assert file.stat().st_size > 5000, file


def test_plot_without_a_stored_profile_draws_the_mvc_alone(stored, tmp_path):
    suite, results = stored
    directory = results / suite.name
    moved = profile_file(directory, "arm", "toppra", "40")
    kept = moved.read_bytes()
    try:
        for method, grid in (("toppra", "40"), ("switching-robust", "")):
            profile_file(directory, "arm", method, grid).unlink()
        files = write_plots(suite, results, problems=["arm"])
        assert any(f.name == "phase_plane_arm.png" for f in files)
    finally:
        moved.write_bytes(kept)


def test_unknown_problem_is_one_line(stored, capsys):
    suite, results = stored
    with pytest.raises(PlotError, match="--problem: 'nope' not in suite figures"):
        write_plots(suite, results, problems=["nope"])
    code = main(["plot", "--suite", suite.file, "--results", str(results), "--problem", "nope"])
    assert code == 2
    assert "nope" in capsys.readouterr().err


def test_solve_plot_writes_one_figure(tmp_path):
    problem = Path(__file__).resolve().parents[2] / "bench" / "problems" / "planar_2r_mvc.toml"
    target = tmp_path / "solve.png"
    code = main(["solve", str(problem), "--method", "toppra", "--grid", "50", "--plot", str(target)])
    assert code in (0, 1) and target.stat().st_size > 5000


def test_long_profiles_are_stored_thinned_and_keep_their_duration():
    from toppbench.profile_store import profile_arrays, profile_from_arrays

    s = np.linspace(0.0, 1.0, 20001)
    speed = np.sqrt(np.minimum(s, 1 - s)) + 0.1
    for profile in (PhaseProfile(s, speed),
                    SmoothPhaseProfile.from_knots(s, speed, np.gradient(speed**2 / 2, s))):
        arrays = profile_arrays(profile, limit=2001)
        assert arrays["s"].size <= 2001 + 2 and int(arrays["knot_count"]) == 20001
        thinned = profile_from_arrays(arrays)
        assert type(thinned) is type(profile)
        assert thinned.s[0] == 0.0 and thinned.s[-1] == 1.0
        assert thinned.time_law().duration == pytest.approx(profile.time_law().duration, rel=1e-5)


def test_a_custom_suite_draws_its_first_problem_and_its_first_multi_joint_one(stored):
    from toppbench.plots import chosen_problems

    suite, _ = stored
    assert chosen_problems(suite) == ["swing", "arm"]
    assert chosen_problems(suite, ["arm", "arm"]) == ["arm"]
