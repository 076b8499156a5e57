"""The wheel: built without warnings, installed into a fresh venv, it runs from outside the repository.

The fresh venv gets the wheel alone (``--no-deps``, no index); its dependencies come from this
interpreter's site-packages through a ``.pth`` file, so the test needs no network and no
download, while toppbench itself can only come from the wheel.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from readme import doc_block, readme_block, shell_commands

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
SOURCE_IGNORE = shutil.ignore_patterns(".git", ".venv", "results", "build", "dist", "*.egg-info", "__pycache__",
                                       ".pytest_cache", ".benchmarks", "out")


# Generous: the fresh venv has no numba disk cache, so its first switching-robust solve compiles
# (tens of CPU-s), and make test often runs on 2 cores loaded by other work. A hang still ends.
PROCESS_TIMEOUT = 1200


def _run(command, cwd, env=None, timeout=PROCESS_TIMEOUT):
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{command} exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def _setuptools_is_recent() -> bool:
    try:
        import setuptools
    except ImportError:
        return False
    return int(setuptools.__version__.split(".")[0]) >= 77


def _dependency_dirs() -> list[str]:
    """This interpreter's site-packages folders (where numpy, pinocchio, ... live)."""
    dirs = [p for p in sys.path if p.rstrip("/").endswith("site-packages") and Path(p).is_dir()]
    return list(dict.fromkeys(dirs))


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"
    shutil.copytree(REPO, source, ignore=SOURCE_IGNORE)
    # Build as a user would, with verbose backend output to look for warnings; byte-compiling
    # is left on (PYTHONDONTWRITEBYTECODE makes setuptools log that it skips it).
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    isolation = ["--no-build-isolation"] if _setuptools_is_recent() else []  # offline when setuptools >= 77 is here
    build = _run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", *isolation, "-w", str(root / "dist"), "."],
                 cwd=source, env=env)
    wheels = list((root / "dist").glob("toppbench-*.whl"))
    assert len(wheels) == 1
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=root)
    python = venv / "bin" / "python"
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root)
                .stdout.strip())
    before = {p.name for p in site.iterdir()}
    _run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", str(wheels[0])], cwd=root)
    after = {p.name for p in site.iterdir()}
    (site / "zz_toppbench_test_dependencies.pth").write_text("\n".join(_dependency_dirs()) + "\n")
    outside = root / "outside"
    outside.mkdir()
    clean_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return {"root": root, "venv": venv, "python": python, "site": site, "new": after - before, "build": build,
            "outside": outside, "env": clean_env}


def test_the_build_backend_prints_no_warning(installed):
    output = installed["build"].stdout + installed["build"].stderr
    warnings = [line for line in output.splitlines() if re.search(r"warn", line, re.I)]
    assert not warnings, "\n".join(warnings)


def test_only_toppbench_lands_in_site_packages(installed):
    assert installed["new"] == {"toppbench", f"toppbench-{_version(installed)}.dist-info"}
    shown = _run([str(installed["python"]), "-m", "pip", "show", "-f", "toppbench"], cwd=installed["outside"],
                 env=installed["env"]).stdout
    assert f"Location: {installed['site']}" in shown
    files = [line.strip() for line in shown.split("Files:", 1)[1].splitlines() if line.strip()]
    tops = {f.split("/")[0] for f in files if not f.startswith("..")}  # "../../../bin/toppbench" is the script
    assert tops == installed["new"]
    for data in ("toppbench/suites/default.toml", "toppbench/suites/quick.toml", "toppbench/suites/guard.toml",
                 "toppbench/suites/guard/thresholds.toml", "toppbench/suites/guard/reference.csv",
                 "toppbench/suites/quick/reference.csv",
                 "toppbench/problems/two_link.urdf", "toppbench/problems/planar_2r_mvc.toml"):
        assert data in files, data


def _version(installed):
    return _run([str(installed["python"]), "-c", "import importlib.metadata as m; print(m.version('toppbench'))"],
                cwd=installed["outside"], env=installed["env"]).stdout.strip()


def test_the_installed_package_runs_a_built_in_case_from_outside_the_repository(installed, tmp_path):
    toppbench = str(installed["venv"] / "bin" / "toppbench")
    env = {**installed["env"], "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    where = _run([str(installed["python"]), "-c", "import toppbench; print(toppbench.__file__)"],
                 cwd=installed["outside"], env=env).stdout.strip()
    assert Path(where).is_relative_to(installed["site"])
    version = _run([toppbench, "--version"], cwd=installed["outside"], env=env).stdout.strip()
    assert version == f"toppbench {_version(installed)}"  # an installed copy has no git commit
    results = tmp_path / "results"
    # A default-suite case from a problem file with a URDF: both are package data.
    _run([toppbench, "run", "--suite", "default", "--only-problem", "two_link_urdf",
          "--only-method", "switching-robust",
          "--results", str(results), "--jobs", "1", "--no-references", "--timeout", str(PROCESS_TIMEOUT)],
         cwd=installed["outside"], env=env)
    rows = (results / "default" / "results.csv").read_text().splitlines()
    assert len(rows) == 2 and ",ok,True," in rows[1], rows
    run = json.loads((results / "default" / "run.json").read_text())
    assert run["suite_file"] == "suites/default.toml" and run["toppbench"]["git"] is None
    assert run["machine"]["packages"]["toppbench"] == _version(installed)
    # Every built-in suite loads (its problems validated), and the guard finds its limits and references.
    data = ("from toppbench import guard; from toppbench.suite import SUITES_DIR, load_suite; "
            "suites = sorted(p.stem for p in SUITES_DIR.glob('*.toml')); [load_suite(name) for name in suites]; "
            "assert guard.read_limits() and guard.REFERENCES.is_file(); print(' '.join(suites))")
    assert _run([str(installed["python"]), "-c", data], cwd=installed["outside"], env=env).stdout.split() == \
        ["default", "guard", "quick"]


def test_the_docs_api_example_runs_on_the_installed_package(installed):
    script = installed["outside"] / "api_example.py"
    script.write_text(doc_block("api", "api.md"))
    done = _run([str(installed["python"]), str(script)], cwd=installed["outside"], env=installed["env"])
    assert done.stdout.startswith("ok True ")
    assert (installed["outside"] / "ur5_line.csv").is_file()


def test_the_readme_quick_start_runs_on_the_installed_package(installed, tmp_path):
    """The README's quick start, as a user types it after ``pip install``, from outside the repository."""
    commands = shell_commands(readme_block("quickstart"))
    assert commands[0].startswith("pip install ")  # the fixture installed the wheel instead
    commands = commands[1:]
    assert commands and all(command.startswith("toppbench ") for command in commands)
    env = {**installed["env"], "PATH": f"{installed['venv'] / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
           "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    work = tmp_path / "user"
    work.mkdir()
    printed = {}
    for command in commands:  # each must succeed: 0 means the verifier accepted the answer
        printed[command] = _run(["bash", "-c", command], cwd=work, env=env).stdout
    listing = printed["toppbench list problems"].split()
    assert "pendulum" in listing and "ur5_random" in listing
    assert json.loads(printed["toppbench check pendulum"])["feasible"] is True
    solves = [json.loads(out) for command, out in printed.items() if command.startswith("toppbench solve")]
    assert solves and all(record["verified"] for record in solves)
    written = [words[i + 1] for words in map(str.split, commands) for i, word in enumerate(words[:-1])
               if word in ("--plot", "--out")]
    assert written and all((work / name).stat().st_size > 0 for name in written), written
    script = work / "quick_start.py"
    script.write_text(readme_block("quickstart-api"))
    done = _run([str(installed["python"]), str(script)], cwd=work, env=env)
    assert done.stdout.startswith("ok True ")
