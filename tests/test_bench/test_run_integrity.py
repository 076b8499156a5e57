"""A results folder can't be corrupted, a run can't be fooled by start-up or signals, and no
input of `run`, `reference`, `report`, `plot` or `solve --out` ends in a traceback (issue 12).

Tests with processes wait on events, with generous limits, and never assert wall time: they
hold on a loaded 2-core machine.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import toy_methods  # noqa: F401  (registers the test-only methods here too)
from processes import children, default_interrupt, kill_all, wait_for_rows, wait_gone
from suite_files import PENDULUM, write_suite
from toppbench.cli import main
from toppbench.folder import locked_folder
from toppbench.names import file_stem
from toppbench.reference import ReferenceTable
from toppbench.results import COLUMNS, load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite

TESTS = Path(__file__).resolve().parents[1]
PROBLEMS = TESTS.parent / "bench" / "problems"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
SLOW_16 = 'name = "test-slow"\ngrids = [20, 30, 40, 50, 60, 70, 80, 90]'  # 16 cases of ~0.4 s


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def run_command(suite_file, results, *extra):
    return [sys.executable, "-m", "toppbench.cli", "run", "--suite", str(suite_file), "--results", str(results),
            "--plugin", "toy_methods", "--jobs", "2", "--no-references", *extra]


# --- 3. two commands on one results folder ---------------------------------------------------

def test_two_runs_on_one_folder_leave_one_row_per_case(tmp_path):
    # The first run is held open by a gate (not by timing), so the second always meets its lock.
    suite_file = write_suite(tmp_path, ['name = "test-gate"\ngrids = [20]'], timeout=600)
    results = tmp_path / "results"
    gate = tmp_path / "gate"
    env = {**ENV, "TOPPBENCH_TEST_GATE": str(gate)}
    first = subprocess.Popen(run_command(suite_file, results), env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600
        while not (tmp_path / "gate.waiting").exists():
            assert first.poll() is None and time.monotonic() < deadline, "the first run never started its case"
            time.sleep(0.05)
        second = subprocess.run(run_command(suite_file, results), env=env, capture_output=True, text=True, timeout=600)
        gate.touch()
        assert first.wait(timeout=600) == 0
    finally:
        gate.touch()
        first.kill()
    assert second.returncode == 2
    errors = [line for line in second.stderr.splitlines() if not line.startswith("toppbench: warning: plugin")]
    assert len(errors) == 1 and "is in use by another toppbench command" in errors[0]
    rows = load_rows(results / "mini" / "results.csv")
    keys = list(zip(rows["problem"], rows["method"], rows["grid"], rows["repeat"]))
    assert len(keys) == len(set(keys)) == 2 and set(rows["status"]) == {"ok"}


@pytest.mark.parametrize("command", ["run", "reference", "report", "plot"])
def test_every_writing_command_respects_the_lock(tmp_path, capsys, command):
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    folder = tmp_path / "r" / "mini"
    folder.mkdir(parents=True)
    (folder / "results.csv").write_text(",".join(COLUMNS) + "\n")
    with locked_folder(folder):
        before = {p.name: p.read_bytes() for p in folder.iterdir()}
        assert main([command, "--suite", str(suite_file), "--results", str(tmp_path / "r")]) == 2
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # nothing written
    assert f"is in use by another toppbench command (pid {os.getpid()} since " in one_error_line(capsys)
    # Released: the folder is usable again.
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--no-references"]) == 0


# --- 4. names are strings end to end ---------------------------------------------------------

@pytest.mark.parametrize("names", [["01", "02"], ["1e3"], ["007.50", "1"], ["NA", "nan", "True"], ["file 001.toml"]])
def test_names_that_look_like_numbers_resume(tmp_path, names):
    # A column of number-like names only is what pandas re-types (01 -> 1, 1e3 -> 1000.0).
    text = ""
    for name in names:
        if name.startswith("file "):
            (tmp_path / name[5:]).write_text(PENDULUM)
            text += f'[[problems]]\nfile = "{name[5:]}"\n'
        else:
            text += f'[[problems]]\nname = "{name}"\n{PENDULUM}'
    (tmp_path / "names.toml").write_text(text + '[[methods]]\nname = "toppra"\ngrids = [20]\n'
                                         '[[methods]]\nname = "switching"\n')
    expected = [n[5:-5] if n.startswith("file ") else n for n in names]
    suite = load_suite(str(tmp_path / "names.toml"))
    # Interrupted after toppra's rows (only toppra run): the next run resumes them.
    file = run_suite(suite, tmp_path / "r", jobs=1, only_method="toppra", progress=False, compute_references=False)
    first = load_rows(file)
    assert list(first["problem"]) == expected and set(first["status"]) == {"ok"}
    run_suite(suite, tmp_path / "r", jobs=1, progress=False, compute_references=False)
    again = load_rows(file)
    toppra = again[again["method"] == "toppra"]
    assert list(toppra["problem"]) == expected  # resumed: no toppra row added
    assert list(toppra["solve_s"]) == list(first["solve_s"])  # and none solved again


def test_reference_names_are_read_back_as_text(tmp_path):
    file = tmp_path / "reference.csv"
    ReferenceTable(file).append({"problem": "01", "reference_duration": 1.5, "confirmed": True, "source": "a+b"})
    ReferenceTable(file).append({"problem": "1e3", "reference_duration": 2.5, "confirmed": True, "source": "a+b"})
    table = ReferenceTable(file)
    assert table.has("01") and table.has("1e3") and not table.has("1")
    assert table.duration("01") == 1.5 and table.duration("1e3") == 2.5


@pytest.mark.parametrize("name, shown", [(r"a\nb", r"'a\nb' contains the control character '\n'"),
                                         (r"tab\there", r"contains the control character '\t'"),
                                         ("a/b", "contains the path separator '/'"),
                                         ("..", "'..' is not a usable name")])
def test_a_problem_name_that_cannot_be_a_key_is_rejected(tmp_path, capsys, name, shown):
    file = tmp_path / "s.toml"
    file.write_text(f'[[problems]]\nname = "{name}"\n{PENDULUM}[[methods]]\nname = "toppra"\n')
    assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    line = one_error_line(capsys)
    assert "problems[0]: name: " in line and shown in line
    assert not (tmp_path / "r").exists()


# --- 6. a worker's start-up is not on a case's clock -------------------------------------------

def test_a_replacement_workers_start_up_is_not_charged_to_the_next_case(tmp_path, monkeypatch):
    # Every worker takes 4 s to import (as heavy imports on a loaded machine can), more than the
    # 3 s timeout; toppra's cases take ~0.02 s. With one worker, each test-sleep timeout replaces
    # it, and the toppra case after it runs on the new worker.
    monkeypatch.setenv("TOPPBENCH_TEST_IMPORT_DELAY", "4")
    suite = load_suite(str(write_suite(tmp_path, ['name = "test-sleep"', 'name = "toppra"\ngrids = [50]'])))
    rows = load_rows(run_suite(suite, tmp_path / "r", jobs=1, timeout=3.0, plugins=["toy_methods"], progress=False,
                               compute_references=False))
    status = {(r.problem, r.method): r.status for r in rows.itertuples()}
    assert status == {("swing", "test-sleep"): "timeout", ("swing", "toppra"): "ok",
                      ("swing2", "test-sleep"): "timeout", ("swing2", "toppra"): "ok"}


# --- 7, 8, 11. suite files: where they write, timeouts, duplicates, malformed values ------------

@pytest.mark.parametrize(
    "text, expected",
    [
        ('name = "../../escaped"\n', "name: '../../escaped' contains the path separator '/'"),
        ('name = "/tmp/escaped"\n', "name: '/tmp/escaped' contains the path separator '/'"),
        ('name = ".."\n', "name: '..' is not a usable name"),
        ('name = 7\n', "name: expected a non-empty string, got 7"),
        ("timeout = nan\n", "timeout: expected seconds > 0 and <= 86400, got nan"),
        ("timeout = inf\n", "timeout: expected seconds > 0 and <= 86400, got inf"),
        ("timeout = 1e400\n", "timeout: expected seconds > 0 and <= 86400, got inf"),
        ("timeout = 99999999999999999999999999999999\n", "timeout: expected seconds > 0 and <= 86400, got 9999"),
        ("repeats = 1000000\n", "repeats: expected an integer <= 100, got 1000000"),
        ('[[generate]]\nrobots = ["pendulum"]\npaths = 100000000\n', "generate[0].paths: expected an integer <= 10000"),
    ],
)
def test_suite_name_and_timeout_are_validated(tmp_path, capsys, text, expected):
    file = tmp_path / "s.toml"
    file.write_text(text + f'[[problems]]\nname = "a"\n{PENDULUM}[[methods]]\nname = "toppra"\n')
    (tmp_path / "r").mkdir()
    assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r" / "deep")]) == 2
    line = one_error_line(capsys)
    assert str(file) in line and expected in line, line
    assert sorted(tmp_path.rglob("*")) == sorted([file, tmp_path / "r"])  # nothing written anywhere


def test_only_method_and_only_problem_can_be_repeated(tmp_path):
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]', 'name = "switching"',
                                        'name = "switching-robust"'])
    results = tmp_path / "r"
    assert main(["run", "--suite", str(suite_file), "--results", str(results), "--jobs", "1", "--no-references",
                 "--only-method", "toppra", "--only-method", "switching", "--only-problem", "swing",
                 "--only-problem", "swing2"]) == 0
    rows = load_rows(results / "mini" / "results.csv")
    assert sorted(zip(rows["problem"], rows["method"])) == [("swing", "switching"), ("swing", "toppra"),
                                                            ("swing2", "switching"), ("swing2", "toppra")]


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0", "1e6", "abc"])
def test_cli_timeout_follows_the_same_rule(tmp_path, capsys, value):
    suite_file = write_suite(tmp_path, ['name = "toppra"'])
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--timeout", value]) == 2
    assert "--timeout" in one_error_line(capsys)


@pytest.mark.parametrize(
    "body, expected",
    [
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "toppra"\n[[methods]]\nname = "toppra"\n',
         "methods[1].name: method 'toppra' is listed twice"),
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[methods]]\nname = "toppra"\ngrids = [20, 30, 20]\n',
         "methods[0].grids: 20 is listed twice"),
        ('[[problems]]\nname = "a"\n' + PENDULUM + '[[problems]]\nname = "a"\n' + PENDULUM
         + '[[methods]]\nname = "switching"\n', "problems: the name 'a' is used twice"),
    ],
)
def test_duplicate_keys_in_a_suite_exit_2_naming_the_duplicate(tmp_path, capsys, body, expected):
    file = tmp_path / "s.toml"
    file.write_text(body)
    assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    assert expected in one_error_line(capsys)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("problems = 5\n", "problems: expected a list of problem tables"),
        ("methods = 5\n[[problems]]\nname = \"a\"\n" + PENDULUM, "methods: expected a list of method tables"),
        ("generate = 5\n", "generate: expected a list of generator tables"),
        ('[variants]\nx = 5\n[[generate]]\nrobots = ["planar_2r"]\nvariants = ["x"]\n',
         "variants: expected a table of named robot-field tables"),
        ('[[generate]]\nrobots = ["planar_2r"]\nvariants = "rigid"\n', "generate[0].variants: expected a list"),
    ],
)
def test_malformed_suite_values_are_one_line(tmp_path, capsys, text, expected):
    file = tmp_path / "s.toml"
    file.write_text(text)
    assert main(["run", "--suite", str(file), "--results", str(tmp_path / "r")]) == 2
    line = one_error_line(capsys)
    assert str(file) in line and expected in line, line


def test_a_suite_file_that_is_not_utf8_is_one_line(tmp_path, capsys):
    file = tmp_path / "s.toml"
    file.write_bytes(b'name = "caf\xe9"\n')
    assert main(["run", "--suite", str(file)]) == 2
    assert "not UTF-8 text" in one_error_line(capsys)
    (tmp_path / "p.toml").write_bytes(b'[robot]\nname = "pendulum" # \xff\n')
    file.write_text('[[problems]]\nfile = "p.toml"\n[[methods]]\nname = "toppra"\n')
    assert main(["run", "--suite", str(file)]) == 2
    assert "p.toml: not UTF-8 text" in one_error_line(capsys)


# --- 9. orphans and signals --------------------------------------------------------------------

pytestmark_linux = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


@pytestmark_linux
def test_busy_workers_die_with_a_killed_driver(tmp_path):
    marks = tmp_path / "marks"
    marks.mkdir()
    suite_file = write_suite(tmp_path, ['name = "test-sleep"'])
    driver = subprocess.Popen(run_command(suite_file, tmp_path / "r"), env={**ENV, "TOPPBENCH_TEST_MARKS": str(marks)},
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    busy: list[int] = []
    try:
        deadline = time.monotonic() + 180
        while len(busy) < 2 and time.monotonic() < deadline:
            busy = [int(p.name) for p in marks.iterdir()]
            time.sleep(0.1)
        assert len(busy) == 2, "the workers did not start their cases"
        driver.kill()  # the driver only, as the OOM killer would
        driver.wait()
        assert wait_gone(busy) == []
    finally:
        driver.kill()
        kill_all(busy)


@pytestmark_linux
@pytest.mark.parametrize("how", ["SIGTERM to the driver", "Ctrl-C to the process group"])
def test_sigterm_and_ctrl_c_stop_cleanly_and_keep_the_rows(tmp_path, how):
    suite_file = write_suite(tmp_path, [SLOW_16])
    results = tmp_path / "results"
    csv_file = results / "mini" / "results.csv"
    driver = subprocess.Popen(run_command(suite_file, results), env=ENV, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, start_new_session=True,
                              preexec_fn=default_interrupt)
    workers: list[int] = []
    try:
        wait_for_rows(csv_file, 3, driver)
        workers = children(driver.pid)
        if how.startswith("SIGTERM"):
            driver.send_signal(signal.SIGTERM)
        else:
            os.killpg(driver.pid, signal.SIGINT)
        _, stderr = driver.communicate(timeout=120)
    finally:
        driver.kill()
    assert driver.returncode == (143 if how.startswith("SIGTERM") else 130)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    stops = [line for line in stderr.splitlines() if line.startswith("toppbench: stopped")]
    name = "SIGTERM" if how.startswith("SIGTERM") else "SIGINT"
    assert stops == [f"toppbench: stopped by {name}; rows already written are kept (run the same command again "
                     "to resume)"], stderr
    assert workers and wait_gone(workers) == []
    kept = load_rows(csv_file)
    assert 3 <= len(kept) < 16 and set(kept["status"]) == {"ok"}
    subprocess.run(run_command(suite_file, results), env=ENV, check=True, capture_output=True, timeout=300)
    after = load_rows(csv_file)
    assert len(after) == len(set(zip(after["problem"], after["grid"]))) == 16


# --- 10. reference failures are rows -----------------------------------------------------------

def test_a_reference_that_times_out_is_a_recorded_failure(tmp_path, capsys):
    suite_file = write_suite(tmp_path, ['name = "toppra"'], problems=1)
    # 10 ms cannot hold the reference computation (switching, toppra at N = 16000, casadi at 4000).
    assert main(["reference", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--timeout", "0.01",
                 "--jobs", "1"]) == 0
    table = ReferenceTable(tmp_path / "r" / "mini" / "reference.csv")
    row = table.rows["swing"]
    assert row["confirmed"] == "False" and row["note"].startswith("timeout: no answer within 0.01 s")
    assert table.duration("swing") is None


# --- 11. results folders and files, solve --out, plugins ------------------------------------------

def corrupt_contents():
    rng = np.random.default_rng(12)
    header = ",".join(COLUMNS)
    row = ",".join(["swing", "pendulum", "1", "inline", "rigid", "toppra", "20", "0", "ok", "True"] + [""] * 13)
    return {
        "random bytes": rng.integers(0, 256, 3000, dtype=np.uint8).tobytes(),
        "text without a newline": bytes(rng.integers(ord("a"), ord("z") + 1, 3000, dtype=np.uint8)),
        "an extra column": (f"{header}\n{row},extra\n").encode(),
        "a missing column": (f"{header}\n{row.rsplit(',', 1)[0]}\n").encode(),
        # The README's old 21-column list (two columns missing in the middle): not a schema
        # toppbench ever wrote, unlike a prefix of the current one, which is upgraded.
        "an old header": (",".join(COLUMNS[:5] + COLUMNS[7:23]) + "\n" + ",".join(row.split(",")[:21]) + "\n").encode(),
        "text in a number column": (f"{header}\n{row.replace(',0,ok', ',zero,ok')}\n").encode(),
    }


@pytest.mark.parametrize("what", sorted(corrupt_contents()))
def test_a_corrupt_results_file_is_refused_and_left_alone(tmp_path, capsys, what):
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    folder = tmp_path / "r" / "mini"
    folder.mkdir(parents=True)
    data = corrupt_contents()[what]
    (folder / "results.csv").write_bytes(data)
    for command in ("run", "report"):
        assert main([command, "--suite", str(suite_file), "--results", str(tmp_path / "r")]) == 2
        line = one_error_line(capsys)
        assert str(folder / "results.csv") in line and "move it away" in line, line
    assert (folder / "results.csv").read_bytes() == data


def test_a_results_root_that_is_a_file_is_one_line(tmp_path, capsys):
    suite_file = write_suite(tmp_path, ['name = "toppra"'])
    (tmp_path / "file").write_text("not a folder")
    for command in ("run", "reference", "plot"):
        assert main([command, "--suite", str(suite_file), "--results", str(tmp_path / "file")]) == 2
        assert "--results: cannot write into" in one_error_line(capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_results_root_is_one_line(tmp_path, capsys):
    suite_file = write_suite(tmp_path, ['name = "toppra"'])
    root = tmp_path / "ro"
    root.mkdir()
    root.chmod(0o500)
    try:
        assert main(["run", "--suite", str(suite_file), "--results", str(root)]) == 2
        assert "--results: cannot write into" in one_error_line(capsys)
    finally:
        root.chmod(0o700)


def test_report_without_results_is_one_line(tmp_path, capsys):
    suite_file = write_suite(tmp_path, ['name = "toppra"'])
    assert main(["report", "--suite", str(suite_file), "--results", str(tmp_path / "none")]) == 2
    assert "no results for suite mini" in one_error_line(capsys)


def test_plot_file_names_stay_in_the_plots_folder():
    for name, start in (("a/b", "a_b-"), ("..", "_.-"), ("../x", "_._x-")):
        assert file_stem(name).startswith(start) and "/" not in file_stem(name)
    assert file_stem("ur5-s0-rigid") == "ur5-s0-rigid" and file_stem("pendulum_swing") == "pendulum_swing"


@pytest.mark.parametrize("where", ["a folder", "a missing folder"])
def test_solve_out_that_cannot_be_written_still_prints_the_record(tmp_path, capsys, where):
    out = tmp_path if where == "a folder" else tmp_path / "missing" / "t.csv"
    code = main(["solve", str(PROBLEMS / "pendulum.toml"), "--method", "switching", "--out", str(out)])
    captured = capsys.readouterr()
    record = json.loads(captured.out)
    assert code == 2 and record["verified"] is True and "cannot write" in record["trajectory_error"]
    # One error line (the pendulum's unapplied model velocity limit adds its own note line).
    errors = [line for line in captured.err.splitlines() if "error" in line]
    assert errors == [f"toppbench: error: {record['trajectory_error']}"]


def test_a_plugin_that_raises_is_one_line(tmp_path, capsys):
    suite_file = write_suite(tmp_path, ['name = "toppra"'])
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"),
                 "--plugin", "toy_broken_plugin"]) == 2
    line = one_error_line(capsys)
    assert "--plugin: importing 'toy_broken_plugin' raised RuntimeError: planted failure" in line


def test_sweep_out_that_is_a_folder_is_one_line(tmp_path, capsys):
    assert main(["sweep", "--robots", "planar_2r", "--paths", "1", "--out", str(tmp_path)]) == 2
    assert one_error_line(capsys).startswith(f"toppbench: error: --out: cannot write {tmp_path}")
