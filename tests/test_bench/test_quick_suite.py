"""The quick suite ships its reference optima (package data), so `run --suite quick` computes none."""

import pandas as pd
import pytest

import toppbench.reference
from toppbench.reference import ReferenceTable
from toppbench.runner import run_suite, shipped_references
from toppbench.suite import SUITES_DIR, load_suite


def test_the_quick_suite_ships_a_confirmed_reference_for_every_problem():
    suite = load_suite("quick")
    shipped = shipped_references(suite)
    assert shipped == SUITES_DIR / "quick" / "reference.csv"
    table = ReferenceTable(shipped)
    assert sorted(table.rows) == sorted(p.name for p in suite.problems)
    assert all(str(row["confirmed"]) == "True" for row in table.rows.values())


def test_a_suite_file_outside_the_package_ships_none(tmp_path):
    copy = tmp_path / "quick.toml"
    copy.write_text((SUITES_DIR / "quick.toml").read_text())
    assert shipped_references(load_suite(str(copy))) is None


@pytest.fixture
def no_reference_computed(monkeypatch):
    def refuse(problems, *args, **kwargs):
        if problems:
            raise AssertionError(f"computed references of {[p.name for p in problems]}")
        return []

    monkeypatch.setattr(toppbench.reference, "reference_tasks", refuse)


def test_run_quick_uses_the_shipped_references(tmp_path, no_reference_computed):
    suite = load_suite("quick")
    file = run_suite(suite, tmp_path, jobs=1, only_method="toppra", only_problem="point_mass_line",
                     progress=False)
    shipped = shipped_references(suite)
    assert (tmp_path / "quick" / "reference.csv").read_bytes() == shipped.read_bytes()
    row = pd.read_csv(file).iloc[0]
    assert bool(row["verified"]) and row["reference_duration"] == pytest.approx(
        float(ReferenceTable(shipped).rows["point_mass_line"]["reference_duration"]), rel=1e-15)


def test_references_already_in_the_folder_are_kept(tmp_path, no_reference_computed):
    suite = load_suite("quick")
    folder = tmp_path / "quick"
    folder.mkdir()
    own = shipped_references(suite).read_text().replace("point_mass_line,0.89", "point_mass_line,0.99")
    (folder / "reference.csv").write_text(own)
    run_suite(suite, tmp_path, jobs=1, only_method="toppra", only_problem="point_mass_line", progress=False)
    assert (folder / "reference.csv").read_text() == own
