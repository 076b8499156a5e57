"""Rows can't be impersonated, lost on a rerun, stale, or mixed up by file names (issue 24: items
2, 3, 5, 6, 7, 8), and plugins fit the suite workflow (issue 29: item 8).

Misbehaving methods are test-only plugins written to ``tmp_path``, as ``toy_methods`` is.
Tests with processes use generous limits and never assert wall time.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from suite_files import PENDULUM, write_suite
from toppbench import runner
from toppbench.cli import main
from toppbench.methods.base import REGISTRY, register
from toppbench.names import file_stem
from toppbench.profile_store import profile_file
from toppbench.reference import ReferenceTable
from toppbench.results import load_rows
from toppbench.runner import run_suite
from toppbench.suite import load_suite

TESTS = Path(__file__).resolve().parents[1]
REPO = TESTS.parent
PROBLEMS = REPO / "bench" / "problems"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])}

ECHO_PLUGIN = '''
from toppbench import register
from toppbench.methods import get_method


@register("test-echo")
class Echo:
    """switching's answer under another name."""

    name, uses_grid = "test-echo", False

    def solve(self, problem, options):
        return get_method("switching").solve(problem, options)


@register("test-echo-unused")
class EchoUnused(Echo):
    name = "test-echo-unused"
'''


def error_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def plugin_file(tmp_path, text, name="plugin.py"):
    file = tmp_path / name
    file.write_text(text)
    return file


# --- 24.2: a plugin cannot replace a method, cannot shadow a package, and is recorded ---------

REPLACING_PLUGIN = '''
from toppbench import PhaseProfile, Solution, Status, register


@register("toppra")
class FakeToppra:
    name, uses_grid = "toppra", True

    def solve(self, problem, options):
        return Solution(Status.OK, profile=PhaseProfile([0.0, 0.5, 1.0], [0.0, 1.0, 0.0]))
'''


def test_a_plugin_registering_a_built_in_name_is_refused_in_one_line(tmp_path, capsys):
    plugin = plugin_file(tmp_path, REPLACING_PLUGIN, "replacing.py")
    built_in = REGISTRY["toppra"]
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    for command in (["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--no-references"],
                    ["solve", str(PROBLEMS / "pendulum.toml"), "--method", "toppra"]):
        assert main([*command, "--plugin", str(plugin)]) == 2
        lines = error_lines(capsys)
        assert len(lines) == 1 and "method name 'toppra' is already registered by toppbench.methods" in lines[0], lines
    assert REGISTRY["toppra"] is built_in  # still toppbench's toppra
    assert not (tmp_path / "r").exists()


def test_a_plugin_file_named_like_a_package_does_not_shadow_it(tmp_path):
    # The plugin's method calls toppra's, which imports the toppra package: a plugin imported
    # as module "toppra" would hide it ("'toppra' is not a package").
    plugin = plugin_file(tmp_path, ECHO_PLUGIN.replace('get_method("switching")', 'get_method("toppra")')
                         .replace('uses_grid = "test-echo", False', 'uses_grid = "test-echo", True'), "toppra.py")
    elsewhere = tmp_path / "elsewhere"  # not the plugin's folder: `python -m` puts the working directory on sys.path
    elsewhere.mkdir()
    done = subprocess.run([sys.executable, "-m", "toppbench.cli", "solve", str(PROBLEMS / "pendulum.toml"),
                           "--method", "test-echo", "--grid", "100", "--plugin", str(plugin)],
                          env=ENV, capture_output=True, text=True, timeout=600, cwd=elsewhere)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["verified"] is True and "Traceback" not in done.stderr


def test_run_json_and_rows_record_the_plugin_and_its_hash(tmp_path):
    plugin = plugin_file(tmp_path, ECHO_PLUGIN, "echo.py")
    digest = __import__("hashlib").sha256(plugin.read_bytes()).hexdigest()
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--jobs", "1",
                 "--no-references", "--plugin", str(plugin), "--method", "test-echo"]) == 0
    folder = tmp_path / "r" / "mini"
    run = json.loads((folder / "run.json").read_text())
    assert run["plugins"] == [{"plugin": "echo.py", "sha256": digest, "methods": ["test-echo", "test-echo-unused"]}]
    rows = load_rows(folder / "results.csv")
    labels = dict(zip(rows["method"], rows["plugin"]))
    assert labels == {"toppra": "", "test-echo": f"echo.py@{digest[:16]}"}
    assert rows[rows["method"] == "test-echo"]["verified"].all()


# --- 24.8: method names are validated where they are registered -----------------------------

@pytest.mark.parametrize("name", ["bad\nname", "../../escape", "a/b", "Upper", "under_score", "with space", "",
                                  "-leading", "x" * 65, 7])
def test_an_invalid_method_name_is_refused_at_registration(name):
    from toppbench.methods.base import RegistrationError

    with pytest.raises(RegistrationError, match="is not valid: expected 1 to 64 characters"):
        register(name)
    assert name not in REGISTRY


def test_a_plugin_with_an_invalid_method_name_is_one_line_exit_2(tmp_path, capsys):
    plugin = plugin_file(tmp_path, ECHO_PLUGIN.replace('@register("test-echo")', '@register("bad\\nname")'), "bad.py")
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--plugin", str(plugin)]) == 2
    lines = error_lines(capsys)
    assert len(lines) == 1 and "method name 'bad\\nname' is not valid" in lines[0], lines
    assert not (tmp_path / "r").exists()


def test_the_same_plugin_source_imported_from_two_places_registers_once(tmp_path):
    from toppbench.methods.base import RegistrationError
    from toppbench.plugins import import_plugin

    first = plugin_file(tmp_path, ECHO_PLUGIN.replace("test-echo", "test-twice"), "a.py")
    (tmp_path / "elsewhere").mkdir()
    second = plugin_file(tmp_path / "elsewhere", first.read_text(), "a.py")
    assert import_plugin(str(first)) is import_plugin(str(second))
    changed = plugin_file(tmp_path / "elsewhere", first.read_text() + "\n# changed\n", "b.py")
    with pytest.raises(RegistrationError, match="'test-twice' is already registered"):
        import_plugin(str(changed))


# --- 24.3: reference --rerun replaces rows in place and resumes ------------------------------

LINE = 'robot = {{ name = "point_mass", torque_limit = [2.0] }}\npath = {{ waypoints = [[0.0], [{end}]] }}\n'
CHEAP = "closed_form,switching_robust"


def four_lines(tmp_path, ends=(0.5, 0.25, 0.75, 1.0)):
    text = 'name = "lines"\n'
    for index, end in enumerate(ends):
        text += f'[[problems]]\nname = "line{index}"\n' + LINE.format(end=end)
    text += '[[methods]]\nname = "switching"\n'
    file = tmp_path / "lines.toml"
    file.write_text(text)
    return file


def reference_command(file, results, *extra):
    return ["reference", "--suite", str(file), "--results", str(results), "--jobs", "1", "--candidates", CHEAP, *extra]


def test_reference_rerun_of_a_sample_keeps_the_other_rows(tmp_path, capsys):
    file = four_lines(tmp_path)
    results = tmp_path / "r"
    assert main(reference_command(file, results)) == 0
    csv_file = results / "lines" / "reference.csv"
    before = ReferenceTable(csv_file).rows
    lines = csv_file.read_text().splitlines()
    capsys.readouterr()
    assert main(reference_command(file, results, "--rerun", "--sample", "1")) == 0
    assert "1 computed" in capsys.readouterr().out
    after = ReferenceTable(csv_file).rows
    assert list(after) == ["line0", "line1", "line2", "line3"]  # was cut to ["line0"]
    assert csv_file.read_text().splitlines()[2:] == lines[2:]  # the others untouched
    assert after["line0"]["reference_duration"] == before["line0"]["reference_duration"]
    assert not (results / "lines" / "reference.rerun.json").exists()


def test_an_interrupted_reference_rerun_keeps_every_row_and_resumes(tmp_path, capsys, monkeypatch):
    file = four_lines(tmp_path)
    results = tmp_path / "r"
    assert main(reference_command(file, results)) == 0
    csv_file = results / "lines" / "reference.csv"
    original = runner.run_tasks

    def interrupted(tasks, on_result, **options):
        def one_then_stop(task, row):
            on_result(task, row)
            raise KeyboardInterrupt  # Ctrl-C after the first recomputed row

        original(tasks, one_then_stop, **options)

    monkeypatch.setattr(runner, "run_tasks", interrupted)
    assert main(reference_command(file, results, "--rerun")) == 130
    assert list(ReferenceTable(csv_file).rows) == ["line0", "line1", "line2", "line3"]  # was 1 of 4
    monkeypatch.setattr(runner, "run_tasks", original)
    capsys.readouterr()
    assert main(reference_command(file, results, "--rerun")) == 0  # the same command again
    assert "(3 computed" in capsys.readouterr().out  # goes on with the three left
    assert list(ReferenceTable(csv_file).rows) == ["line0", "line1", "line2", "line3"]
    assert not (results / "lines" / "reference.rerun.json").exists()
    assert main(reference_command(file, results, "--rerun")) == 0  # finished: a new rerun starts over
    assert "(4 computed" in capsys.readouterr().out


# --- 24.5: a changed problem (or options, or plugin) is solved again ---------------------------

def test_a_changed_problem_or_options_is_solved_again_and_its_reference_recomputed(tmp_path, capsys):
    suite_text = ('name = "mini"\n[references]\ncandidates = ["closed_form", "switching_robust"]\n'
                  + '[[problems]]\nname = "line"\n' + LINE.format(end=0.5)
                  + '[[problems]]\nname = "other"\n' + LINE.format(end=0.25)
                  + '[[methods]]\nname = "switching"\n[[methods]]\nname = "toppra"\ngrids = [20]\n')
    file = tmp_path / "mini.toml"
    file.write_text(suite_text)
    results = tmp_path / "r"
    folder = results / "mini"
    # Interrupted after "line" (only it was run): the next run resumes.
    run_suite(load_suite(str(file)), results, jobs=1, only_problem="line", progress=False)
    first = load_rows(folder / "results.csv").set_index("method")
    old_reference = ReferenceTable(folder / "reference.csv").duration("line")
    assert first.loc["switching", "gap"] == pytest.approx(0.0, abs=1e-6)
    # Same name, new waypoints and torque limit; new toppra options.
    file.write_text(suite_text.replace("[[0.0], [0.5]]", "[[0.0], [0.8]]", 1).replace("[2.0]", "[3.0]", 1)
                    .replace("grids = [20]", 'grids = [20]\noptions = { discretization = "collocation" }'))
    capsys.readouterr()
    run_suite(load_suite(str(file)), results, jobs=1, only_problem="line", progress=True)
    err = capsys.readouterr().err
    assert "2 rows were measured for a problem, method options or plugin that changed since" in err
    second = load_rows(folder / "results.csv")
    assert list(second["problem"]) == ["line", "line"]  # replaced, not added
    second = second.set_index("method")
    new_reference = ReferenceTable(folder / "reference.csv").duration("line")
    assert new_reference is not None and old_reference is not None and new_reference != old_reference
    assert second.loc["switching", "duration"] == pytest.approx(new_reference, rel=1e-6)
    assert second.loc["switching", "gap"] == pytest.approx(0.0, abs=1e-6)  # against the new reference
    assert (second["case_hash"] != first["case_hash"]).all()
    assert len(ReferenceTable(folder / "reference.csv").rows) == 1
    # Unchanged now: resumed, nothing solved again.
    run_suite(load_suite(str(file)), results, jobs=1, only_problem="line", progress=False)
    assert load_rows(folder / "results.csv").set_index("method")["solve_s"].equals(second["solve_s"])


def test_a_changed_plugin_file_solves_its_cases_again(tmp_path):
    plugin = plugin_file(tmp_path, ECHO_PLUGIN.replace("test-echo", "test-edited"), "edited.py")
    suite_file = write_suite(tmp_path, ['name = "test-edited"'])
    # --only-problem: an interrupted run, which the next one resumes unless its inputs changed.
    command = [sys.executable, "-m", "toppbench.cli", "run", "--suite", str(suite_file), "--results",
               str(tmp_path / "r"), "--jobs", "1", "--no-references", "--plugin", str(plugin),
               "--only-problem", "swing"]
    subprocess.run(command, env=ENV, check=True, capture_output=True, timeout=600)
    first = load_rows(tmp_path / "r" / "mini" / "results.csv")
    again = subprocess.run(command, env=ENV, check=True, capture_output=True, text=True, timeout=600)
    assert "solving 0 of 1" in again.stderr  # the same plugin: resumed
    plugin.write_text(plugin.read_text() + "\n# a new version of the method\n")
    edited = subprocess.run(command, env=ENV, check=True, capture_output=True, text=True, timeout=600)
    assert "1 rows were measured for a problem, method options or plugin that changed since" in edited.stderr
    second = load_rows(tmp_path / "r" / "mini" / "results.csv")
    assert len(second) == 1 and second["case_hash"].iloc[0] != first["case_hash"].iloc[0]
    assert second["plugin"].iloc[0] != first["plugin"].iloc[0]


# --- 24.6: a bad profile file costs only its own curve ----------------------------------------

FIGURES = """name = "figures"
[[problems]]
name = "swing"
robot = { name = "pendulum" }
path = { waypoints = [[-1.0], [1.0]] }
[[methods]]
name = "switching-robust"
[[methods]]
name = "toppra"
grids = [40]
"""


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    root = tmp_path_factory.mktemp("figures")
    (root / "figures.toml").write_text(FIGURES)
    run_suite(load_suite(str(root / "figures.toml")), root / "results", jobs=1, progress=False,
              compute_references=False)
    return root


def _bad_file(file: Path, kind: str) -> None:
    data = file.read_bytes()
    file.unlink()
    if kind == "truncated":
        file.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        file.write_bytes(b"")
    elif kind == "symlink to /etc/passwd":
        file.symlink_to("/etc/passwd")
    elif kind == "a missing key":
        np.savez(file, s=np.array([0.0, 1.0]), path_velocity=np.array([0.0, 0.0]))
    elif kind == "a pickled object":
        np.savez(file, kind=np.array("constant"), s=np.array([{"x": 1}], dtype=object))
    elif kind == "a profile its constructor refuses":
        np.savez(file, kind=np.array("constant"), s=np.array([0.0, 0.7, 0.5, 1.0]), path_velocity=np.ones(4),
                 switch_s=np.zeros(0), switch_path_velocity=np.zeros(0))
    elif kind == "a FIFO":
        os.mkfifo(file)


@pytest.mark.parametrize("kind", ["truncated", "empty", "symlink to /etc/passwd", "a missing key", "a pickled object",
                                  "a profile its constructor refuses"])
def test_a_bad_profile_file_costs_only_its_own_curve(figures, tmp_path, capsys, kind):
    root = tmp_path / "copy"
    shutil.copytree(figures, root, symlinks=True)
    folder = root / "results" / "figures"
    bad = profile_file(folder, "swing", "switching-robust", "")
    _bad_file(bad, kind)
    assert main(["plot", "--suite", str(root / "figures.toml"), "--results", str(root / "results"),
                 "--problem", "swing"]) == 0
    lines = error_lines(capsys)
    assert len(lines) == 1 and str(bad) in lines[0] and "drawn without switching-robust" in lines[0], lines
    assert (folder / "plots" / "phase_plane_swing.png").stat().st_size > 0
    assert (folder / "plots" / "joints_swing.png").stat().st_size > 0


def test_a_fifo_in_place_of_a_profile_does_not_hang_plot(figures, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(figures, root, symlinks=True)
    bad = profile_file(root / "results" / "figures", "swing", "switching-robust", "")
    _bad_file(bad, "a FIFO")
    done = subprocess.run([sys.executable, "-m", "toppbench.cli", "plot", "--suite", str(root / "figures.toml"),
                           "--results", str(root / "results"), "--problem", "swing"],
                          env=ENV, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "not a regular file" in done.stderr and done.stderr.count("\n") == 1


# --- 24.7: one file per name ----------------------------------------------------------------

def test_file_stems_are_one_per_name():
    digest = file_stem("swing 1").rsplit("-", 1)[1]
    names = ["swing 1", "swing_1", "swing/1", "swing\\1", "swing:1", ".swing", "_swing", "", "a", "A",
             f"swing_1-{digest}", "ur5-s0-rigid", "ü", "?", "??", "_"]
    stems = [file_stem(name) for name in names]
    assert len(set(stems)) == len(names), dict(zip(names, stems))
    assert all(re.fullmatch(r"[A-Za-z0-9._+=-]+", stem) and not stem.startswith(".") for stem in stems)
    assert file_stem("swing_1") == "swing_1" and file_stem("pendulum_swing") == "pendulum_swing"


def test_problems_whose_names_map_alike_keep_their_own_profile_and_figures(tmp_path, capsys):
    file = tmp_path / "alike.toml"
    file.write_text('name = "alike"\n[[problems]]\nname = "swing 1"\n' + PENDULUM
                    + '[[problems]]\nname = "swing_1"\nrobot = { name = "pendulum" }\n'
                      'path = { waypoints = [[-0.5], [1.2]] }\n[[methods]]\nname = "switching"\n')
    results = tmp_path / "r"
    assert main(["run", "--suite", str(file), "--results", str(results), "--jobs", "1", "--no-references"]) == 0
    folder = results / "alike"
    rows = load_rows(folder / "results.csv").set_index("problem")
    assert rows.loc["swing 1", "duration"] != rows.loc["swing_1", "duration"]
    assert len(list((folder / "profiles").glob("*.npz"))) == 2
    for name in ("swing 1", "swing_1"):
        from toppbench.profile_store import load_case_profile

        profile, _ = load_case_profile(folder, name, "switching", "")
        assert profile.time_law().duration == pytest.approx(rows.loc[name, "duration"], rel=1e-12)
    assert main(["plot", "--suite", str(file), "--results", str(results), "--problem", "swing 1",
                 "--problem", "swing_1"]) == 0
    assert len(list((folder / "plots").glob("phase_plane_*.png"))) == 2
    assert len(list((folder / "plots").glob("joints_*.png"))) == 2


# --- 29.8: plugins in the suite workflow --------------------------------------------------

def test_method_adds_a_plugin_method_to_any_suite_and_unused_ones_get_a_warning(tmp_path, capsys):
    plugin = plugin_file(tmp_path, ECHO_PLUGIN, "echo.py")
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    results = tmp_path / "r"
    assert main(["run", "--suite", str(suite_file), "--results", str(results), "--jobs", "1", "--no-references",
                 "--plugin", str(plugin), "--method", "test-echo", "--method", "toppra-viscous:20,30",
                 "--only-method", "test-echo", "--only-method", "toppra-viscous"]) == 0
    warnings = [line for line in error_lines(capsys) if "warning" in line]
    assert warnings == ["toppbench: warning: plugin echo.py registers test-echo-unused, which this run does not solve "
                        "(add a method to the run with --method NAME, or list it in the suite file)"]
    rows = load_rows(results / "mini" / "results.csv")
    assert sorted(zip(rows["problem"], rows["method"], rows["grid"])) == [
        ("swing", "test-echo", ""), ("swing", "toppra-viscous", "20"), ("swing", "toppra-viscous", "30"),
        ("swing2", "test-echo", ""), ("swing2", "toppra-viscous", "20"), ("swing2", "toppra-viscous", "30")]


@pytest.mark.parametrize("spec, expected", [
    ("nope", "--method: unknown method 'nope'"),
    ("toppra", "--method: 'toppra' is already in suite mini"),
    ("switching:100", "--method: switching is an integration method and takes no grid"),
    ("toppra-viscous:1", "--method toppra-viscous:1: grid: expected an integer from 2 to"),
    ("toppra-viscous:20,20", "a grid is listed twice"),
])
def test_a_bad_method_option_is_one_line(tmp_path, capsys, spec, expected):
    suite_file = write_suite(tmp_path, ['name = "toppra"\ngrids = [20]'])
    assert main(["run", "--suite", str(suite_file), "--results", str(tmp_path / "r"), "--method", spec]) == 2
    lines = error_lines(capsys)
    assert len(lines) == 1 and expected in lines[0], lines
    assert not (tmp_path / "r").exists()


def _docs_blocks(language: str) -> list[str]:
    text = (REPO / "docs" / "plugins.md").read_text(encoding="utf-8")
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def test_the_plugins_page_runs_as_written(tmp_path):
    (plugin_text,) = _docs_blocks("python")
    (suite_text,) = _docs_blocks("toml")
    (tmp_path / "my_methods.py").write_text(plugin_text)
    (tmp_path / "my_suite.toml").write_text(suite_text)
    commands = [line.split()[1:] for block in _docs_blocks("sh") for line in block.splitlines()
                if "my_suite.toml" in line and "--rerun" not in line]
    assert [c[0] for c in commands] == ["run", "report", "plot"]
    script = Path(sys.executable).with_name("toppbench")  # as a user types it, in a fresh process each
    for command in commands:
        prefix = [str(script)] if script.exists() else [sys.executable, "-m", "toppbench.cli"]
        done = subprocess.run([*prefix, *command], cwd=tmp_path, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, (command, done.stderr)
    rows = load_rows(tmp_path / "results" / "my_suite" / "results.csv").set_index("method")
    assert rows["verified"].all()
    assert rows.loc["toppra-slowed", "duration"] == pytest.approx(rows.loc["toppra", "duration"] / 0.9, rel=1e-9)
    assert rows.loc["toppra-slowed", "plugin"].startswith("my_methods.py@")
    assert (tmp_path / "results" / "my_suite" / "README.md").exists()
    assert "toppra-slowed" in pd.read_csv(tmp_path / "results" / "my_suite" / "results.csv")["method"].tolist()
