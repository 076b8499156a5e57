"""The regression guard: the guard suite against committed limits, and proof that it can fail."""


import pytest

from toppbench import guard
from toppbench.case import problem_of
from toppbench.reference import ReferenceTable, candidates, decide
from toppbench.suite import load_suite


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    return guard.measure(tmp_path_factory.mktemp("guard"))


def test_guard_suite_within_its_limits(rows):
    failures = guard.check(rows, guard.read_limits())
    assert not failures, "guard cases outside their limits:\n" + guard.failure_table(failures)


def test_committed_limits_are_not_looser_than_ten_times_the_measured_value(rows):
    """A limit far above what the code measures lets a regression through (the run of the test above)."""
    limits = guard.read_limits()
    loose = []
    for _, row in rows.iterrows():
        limit = limits[guard.case_name(row)]
        for key, measured in (("max_abs_gap", abs(row["gap"])), ("max_violation", row["max_torque_violation"])):
            if key in limit and not limit[key] <= 10.0 * measured + 1e-7:
                loose.append(f"{guard.case_name(row)} {key}: limit {limit[key]:.3g}, measured {measured:.3g}")
    assert not loose, "limits looser than 10 x measured + 1e-7 (run `toppbench guard --update`):\n" + "\n".join(loose)


def test_limits_are_relative_to_the_measured_value_with_the_floor():
    assert guard.limit_of(0.0) == guard.FLOOR and guard.limit_of(-2e-3) == pytest.approx(2e-3 * 1.5 + guard.FLOOR)
    # Not looser than the test above allows, for any measured value; not tighter than the floor.
    for measured in (0.0, 1e-12, 1e-9, 1e-8, 1e-6, 1e-3):
        assert guard.FLOOR <= guard.limit_of(measured) <= 10.0 * measured + 1e-7


@pytest.mark.parametrize("problem", ["pendulum_swing", "planar_2r_mvc"])
def test_committed_reference_is_reproduced_from_scratch(problem):
    committed = ReferenceTable(guard.REFERENCES).rows[problem]
    entry = next(p for p in load_suite("guard").problems if p.name == problem)
    fresh = decide(problem, candidates(problem_of({"problem": problem, "spec": entry.spec,
                                                   "base_dir": entry.base_dir})))
    assert fresh["confirmed"] and str(committed["confirmed"]) == "True"
    spread = float(committed["spread"])
    assert (abs(fresh["reference_duration"] - float(committed["reference_duration"]))
            <= max(spread, 1e-9) * fresh["reference_duration"])


def test_guard_reports_exactly_a_planted_slowdown(rows):
    planted = rows.copy()
    target = (planted["problem"] == "panda-s1-rigid") & (planted["method"] == "toppra") & (planted["grid"] == "1000")
    assert target.sum() == 1
    planted.loc[target, "duration"] *= 1.01  # a wrapper that inflates the duration by 1 %
    planted["gap"] = (planted["duration"] - planted["reference_duration"]) / planted["reference_duration"]
    failures = guard.check(planted, guard.read_limits())
    assert [(f["case"], f["quantity"]) for f in failures] == [("panda-s1-rigid|toppra|1000", "|gap|")]
    table = guard.failure_table(failures)
    assert "| case | quantity | measured | limit | reference |" in table and "panda-s1-rigid|toppra|1000" in table


def test_guard_reports_exactly_a_tightened_limit(rows, tmp_path):
    limits = guard.read_limits()
    case = "ur10-s0-drives|switching-robust|"
    measured = float(rows.loc[(rows["problem"] == "ur10-s0-drives") & (rows["method"] == "switching-robust"),
                              "max_torque_violation"].iloc[0])
    limits[case]["max_violation"] = measured / 2
    copy = tmp_path / "thresholds.toml"
    guard.write_limits(limits, copy)
    failures = guard.check(rows, guard.read_limits(copy))
    assert [(f["case"], f["quantity"]) for f in failures] == [(case, "violation")]


def test_a_changed_status_is_caught(rows):
    changed = rows.copy()
    changed.loc[changed.index[0], "status"] = "failed"
    failures = guard.check(changed, guard.read_limits())
    assert len(failures) == 1 and failures[0]["quantity"] == "status"


def test_guard_refuses_a_folder_another_command_holds_and_leaves_its_references(tmp_path):
    from toppbench.folder import FolderError, locked_folder

    folder = tmp_path / "guard"
    folder.mkdir()
    (folder / "reference.csv").write_text("being written by another command\n")
    with locked_folder(folder):
        with pytest.raises(FolderError):
            guard.measure(tmp_path, jobs=1)
    assert (folder / "reference.csv").read_text() == "being written by another command\n"
