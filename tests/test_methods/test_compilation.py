"""One-time JIT work: the notice while numba compiles toppbench's kernels, and its accounting."""

import os
import subprocess
import sys

# Two small kernels (a second or two of compiling each): the notice is printed once per process,
# however many kernels compile.
COMPILE_TWO = """
import numpy as np
from toppbench.methods.phase_plane.kernels.hermite import hermite_values
from toppbench.methods.phase_plane.kernels.rows import point_bounds
hermite_values(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.ones(1), np.ones(1), np.array([0.5]))
point_bounds(np.zeros((6, 1)), np.ones(1), 0.0)
"""


def _run_with_cache(cache_dir):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    done = subprocess.run([sys.executable, "-c", COMPILE_TWO], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stderr.splitlines()


def test_compiling_prints_one_line_naming_the_cache_and_a_warm_cache_prints_nothing(tmp_path):
    cold = _run_with_cache(tmp_path)
    assert len(cold) == 1 and cold[0].startswith("toppbench: compiling") and str(tmp_path) in cold[0]
    assert any(tmp_path.rglob("*.nbi"))  # the kernels went where the line says
    assert _run_with_cache(tmp_path) == []



AFTER_WARM_UP = """
from toppbench.api import load_problem, solve
from toppbench.methods import compilation
from toppbench.methods.phase_plane.integrator import warm_up
warm_up()
versions = compilation.kernel_versions()
problem = load_problem({"robot": {"name": "ur5"}, "path": {"random": {"seed": 3}}})
assert solve(problem, "switching-robust").verified
solve(problem, "switching")  # verified or not, its answer is sampled by the verifier
print(compilation.kernel_versions() - versions)
"""


def test_after_warm_up_a_fresh_process_compiles_nothing_for_a_solve_and_its_verification():
    # What `make install` leaves in the cache is all a first solve needs: warm_up calls every
    # kernel version that a solve and the verifier's sampling of its answer call.
    done = subprocess.run([sys.executable, "-c", AFTER_WARM_UP], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split() == ["0"]
