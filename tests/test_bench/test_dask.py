"""The runner on Dask: the same rows as the local executor, timeouts, and resume after a kill."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import toy_methods  # noqa: F401  (registers the test-only methods)
from processes import children, default_interrupt, kill_all, wait_gone
from suite_files import write_suite as write_shared
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite

pytest.importorskip("distributed")
TESTS = Path(__file__).resolve().parents[1]


def test_quick_suite_gives_the_same_rows_as_the_local_executor(tmp_path):
    suite = load_suite("quick")
    local = load_rows(run_suite(suite, tmp_path / "local", jobs=2, progress=False, compute_references=False))
    dask = load_rows(run_suite(suite, tmp_path / "dask", jobs=2, progress=False, compute_references=False,
                               executor="dask"))
    assert len(local) == len(dask) == len(suite.cases())
    key = ["problem", "method", "grid", "repeat"]
    assert list(local[key].itertuples(index=False)) == list(dask[key].itertuples(index=False))
    assert list(local["status"]) == list(dask["status"])
    assert list(local["verified"]) == list(dask["verified"])
    for a, b in zip(local["duration"], dask["duration"]):
        assert (a != a and b != b) or abs(a - b) <= 1e-12 * abs(a)


def write_suite(tmp_path, methods):
    return write_shared(tmp_path, methods, name="dmini", problems=1)


def test_a_hanging_method_on_dask_becomes_a_timeout_row(tmp_path):
    suite = load_suite(str(write_suite(tmp_path, ['name = "test-sleep"', 'name = "test-exit"',
                                                   'name = "toppra"\ngrids = [50]'])))
    rows = load_rows(run_suite(suite, tmp_path / "r", jobs=2, timeout=3.0, plugins=["toy_methods"], progress=False,
                               compute_references=False, executor="dask"))
    status = dict(zip(rows["method"], rows["status"]))
    assert status == {"test-sleep": "timeout", "test-exit": "error", "toppra": "ok"}
    assert "exit code 3" in rows.loc[rows["method"] == "test-exit", "message"].iloc[0]


def test_killed_dask_driver_resumes_without_lost_or_duplicated_rows(tmp_path):
    suite_file = write_suite(tmp_path, ['name = "test-slow"\ngrids = [20, 30, 40, 50, 60, 70, 80, 90, 100, 110]'])
    results = tmp_path / "results"
    command = [sys.executable, "-m", "toppbench.cli", "run", "--suite", str(suite_file), "--results", str(results),
               "--plugin", "toy_methods", "--jobs", "2", "--no-references", "--executor", "dask"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}
    runner = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    csv_file = results / "dmini" / "results.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if csv_file.exists() and len(csv_file.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    os.killpg(runner.pid, signal.SIGKILL)
    runner.wait()
    before = load_rows(csv_file)
    assert 2 <= len(before) < 10
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)
    after = load_rows(csv_file)
    keys = list(zip(after["problem"], after["method"], after["grid"]))
    assert len(keys) == len(set(keys)) == 10 and set(after["status"]) == {"ok"}


def dask_command(suite_file, results):
    return [sys.executable, "-m", "toppbench.cli", "run", "--suite", str(suite_file), "--results", str(results),
            "--plugin", "toy_methods", "--jobs", "2", "--no-references", "--executor", "dask"]


def descendants(pid):
    out = []
    for child in children(pid):
        out += [child, *descendants(child)]
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("how", ["SIGKILL to the driver", "Ctrl-C to the process group"])
def test_a_busy_dask_case_ends_with_its_driver(tmp_path, how):
    marks = tmp_path / "marks"
    marks.mkdir()
    suite_file = write_suite(tmp_path, ['name = "test-sleep"'])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
           "TOPPBENCH_TEST_MARKS": str(marks)}
    driver = subprocess.Popen(dask_command(suite_file, tmp_path / "r"), env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, start_new_session=True,
                              preexec_fn=default_interrupt)
    processes: list[int] = []
    try:
        deadline = time.monotonic() + 180
        while not any(marks.iterdir()) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert any(marks.iterdir()), "the case did not start"
        processes = descendants(driver.pid)
        busy = [int(p.name) for p in marks.iterdir()]
        assert set(busy) <= set(processes)
        if how.startswith("SIGKILL"):
            driver.kill()
        else:
            os.killpg(driver.pid, signal.SIGINT)
        _, stderr = driver.communicate(timeout=120)
        assert wait_gone(processes) == []
    finally:
        driver.kill()
        kill_all(processes)
    if how.startswith("Ctrl-C"):
        assert driver.returncode == 130 and "Traceback" not in stderr, stderr
        assert stderr.strip().splitlines()[-1].startswith("toppbench: stopped by SIGINT")
