"""run.json: the fingerprint of a run, resuming only rows of this machine, version and commit, no absolute paths."""

import io
import json
import re
from pathlib import Path

import pandas as pd

from suite_files import write_suite
from toppbench import run_identity
from toppbench.cli import main
from toppbench.results import COLUMNS
from toppbench.runner import run_suite
from toppbench.suite import SUITES_DIR, load_suite

REPO = Path(__file__).resolve().parents[2]


def _machine(**changes):
    machine = run_identity.machine_info()
    machine.update(changes)
    return machine


def _record(machine, complete=False):
    return {"suite": "mini", "suite_file": "mini.toml", "jobs": 1, "executor": "local",
            "fingerprint": run_identity.fingerprint(machine), "toppbench": {}, "complete": complete, "machine": machine}


def _rows(directory, count=2):
    lines = [",".join(COLUMNS)] + [",".join(["p", "r", "1", "", "", "m", "", str(k)] + [""] * (len(COLUMNS) - 8))
                                   for k in range(count)]
    (directory / "results.csv").write_text("\n".join(lines) + "\n")


def test_fingerprint_is_the_machine_and_environment_not_the_date():
    machine = _machine()
    same = run_identity.fingerprint(machine)
    assert run_identity.fingerprint({**machine, "date": "1999-01-01"}) == same
    assert run_identity.fingerprint({**machine, "platform": "another kernel build"}) == same
    for field, value in (("cpu", "Another CPU"), ("cores", 999), ("python", "2.7.18"), ("host_id", "0" * 12)):
        assert run_identity.fingerprint({**machine, field: value}) != same, field
    packages = {**machine["packages"], "numpy": "0.0.1"}
    assert run_identity.fingerprint({**machine, "packages": packages}) != same
    assert machine["packages"]["toppbench"] == run_identity.toppbench_version()


def test_rows_of_another_machine_are_moved_aside_with_one_line(tmp_path):
    old = _machine(cpu="AMD EPYC")
    (tmp_path / "run.json").write_text(json.dumps(_record(old)))
    _rows(tmp_path)
    stream = io.StringIO()
    moved = run_identity.claim_results_folder(tmp_path, _record(_machine(cpu="Intel Xeon")), stream)
    tag = run_identity.fingerprint(old)[:8]
    assert moved == tmp_path / f"results.{tag}.csv" and moved.exists() and not (tmp_path / "results.csv").exists()
    assert json.loads((tmp_path / f"run.{tag}.json").read_text())["machine"]["cpu"] == "AMD EPYC"
    assert json.loads((tmp_path / "run.json").read_text())["machine"]["cpu"] == "Intel Xeon"
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 and "(cpu differ)" in lines[0] and "starting fresh" in lines[0] and moved.name in lines[0]


def test_rows_without_a_fingerprint_are_moved_aside(tmp_path):
    _rows(tmp_path)
    (tmp_path / "run.json").write_text(json.dumps({"suite": "mini", "machine": {"cpu": "AMD EPYC"}}))
    stream = io.StringIO()
    moved = run_identity.claim_results_folder(tmp_path, _record(_machine()), stream)
    assert moved.name == "results.unidentified.csv" and "not marked with the machine" in stream.getvalue()
    _rows(tmp_path)  # a second unidentified set does not overwrite the first
    (tmp_path / "run.json").unlink()
    claimed = run_identity.claim_results_folder(tmp_path, _record(_machine()), io.StringIO())
    assert claimed.name == "results.unidentified.1.csv"


def test_rows_of_an_interrupted_run_of_this_machine_stay_and_keep_their_start_date(tmp_path):
    first = _machine(date="2026-01-01 00:00:00 UTC")
    (tmp_path / "run.json").write_text(json.dumps(_record(first)))
    _rows(tmp_path)
    stream = io.StringIO()
    assert run_identity.claim_results_folder(tmp_path, _record(_machine()), stream) is None
    assert stream.getvalue() == "" and (tmp_path / "results.csv").exists()
    assert json.loads((tmp_path / "run.json").read_text())["machine"]["date"] == "2026-01-01 00:00:00 UTC"


def test_a_header_only_file_is_nothing_to_move(tmp_path):
    (tmp_path / "results.csv").write_text(",".join(COLUMNS) + "\n")
    stream = io.StringIO()
    assert run_identity.claim_results_folder(tmp_path, _record(_machine()), stream) is None and stream.getvalue() == ""


def test_a_run_over_foreign_rows_solves_every_case_and_a_second_run_measures_again(tmp_path, capsys):
    suite = load_suite(str(write_suite(tmp_path, ['name = "toppra"\ngrids = [50]'])))
    results = tmp_path / "results"
    folder = results / "mini"
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps(_record(_machine(cpu="Someone else's CPU"))))
    _rows(folder)
    first = pd.read_csv(run_suite(suite, results, jobs=1, progress=False, compute_references=False))
    assert list(first["problem"]) == ["swing", "swing2"] and first["verified"].all()
    assert "starting fresh" in capsys.readouterr().err
    run = json.loads((folder / "run.json").read_text())
    assert run["fingerprint"] == run_identity.fingerprint(run_identity.machine_info())
    assert run["machine"]["cpu"] == run_identity.cpu_name() and run["suite_file"] == "mini.toml"
    assert run["complete"] is True
    # Issue 29.7: a complete run is never resumed, even on this machine: it is measured again,
    # and its rows are kept aside.
    second = pd.read_csv(run_suite(suite, results, jobs=1, progress=False, compute_references=False))
    assert list(second["problem"]) == ["swing", "swing2"] and second["verified"].all()
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "of a complete run, which a new run measures again" in err
    tag = run["fingerprint"][:8]
    assert pd.read_csv(folder / f"results.{tag}.csv").equals(first)
    assert json.loads((folder / f"run.{tag}.json").read_text())["complete"] is True


def test_an_interrupted_run_resumes_and_a_complete_one_is_recorded(tmp_path, capsys):
    suite = load_suite(str(write_suite(tmp_path, ['name = "toppra"\ngrids = [50]'])))
    results = tmp_path / "results"
    folder = results / "mini"
    first = pd.read_csv(run_suite(suite, results, jobs=1, only_problem="swing", progress=False,
                                  compute_references=False))
    assert json.loads((folder / "run.json").read_text())["complete"] is False  # swing2 has no row yet
    second = pd.read_csv(run_suite(suite, results, jobs=1, progress=False, compute_references=False))
    assert second.iloc[:1].equals(first)  # resumed: swing's row kept as it was, not solved again
    assert list(second["problem"]) == ["swing", "swing2"]
    assert json.loads((folder / "run.json").read_text())["complete"] is True
    assert capsys.readouterr().err == ""
    assert not list(folder.glob("results.*.csv"))


def test_a_run_json_without_completeness_is_taken_as_complete(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({k: v for k, v in _record(_machine()).items() if k != "complete"}))
    _rows(tmp_path)
    stream = io.StringIO()
    moved = run_identity.claim_results_folder(tmp_path, _record(_machine()), stream)
    assert moved is not None and moved.exists() and "of a complete run" in stream.getvalue()


def test_suite_files_are_recorded_without_absolute_paths(tmp_path, monkeypatch):
    assert run_identity.portable_suite_file(SUITES_DIR / "default.toml", SUITES_DIR) == "suites/default.toml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    assert run_identity.portable_suite_file(tmp_path / "sub" / "s.toml", SUITES_DIR) == "sub/s.toml"
    assert run_identity.portable_suite_file("/elsewhere/x/s.toml", SUITES_DIR) == "s.toml"


def test_version_and_commit_never_need_git(monkeypatch, capsys):
    assert main(["--version"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"toppbench {run_identity.toppbench_version()}")
    commit = run_identity.git_commit()
    if commit is not None:  # a checkout: the line names the commit
        assert re.fullmatch(r"[0-9a-f]{40}", commit["commit"]) and commit["commit"][:12] in line
    monkeypatch.setenv("PATH", "")  # no git at all
    assert run_identity.git_commit() is None
    assert run_identity.version_line() == f"toppbench {run_identity.toppbench_version()}"


def test_committed_results_hold_no_absolute_paths():
    pattern = re.compile(r"/(home|work|tmp|Users)/")
    offenders = []
    for file in sorted((REPO / "results").rglob("*")):
        if file.is_file() and file.suffix in {".json", ".csv", ".md", ".toml", ".txt"}:
            if pattern.search(file.read_text(encoding="utf-8", errors="replace")):
                offenders.append(str(file.relative_to(REPO)))
    assert not offenders, offenders
