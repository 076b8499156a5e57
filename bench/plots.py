"""Paper-style figures of a suite's results, as PNG under ``results/<suite>/plots/``.

Nothing here shows a window: figures are drawn on matplotlib's Agg canvas and saved.
"""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from toppbench.case import problem_of  # noqa: E402
from toppbench.folder import locked_folder  # noqa: E402
from toppbench.names import file_stem  # noqa: E402
from toppbench.reference import ReferenceTable  # noqa: E402
from toppbench.report import _label, with_references  # noqa: E402
from toppbench.results import load_rows  # noqa: E402
from toppbench.runner import results_dir  # noqa: E402
from toppbench.suite import Suite  # noqa: E402
from toppbench.verify import joint_trajectory  # noqa: E402
from toppbench.methods.base import MethodOptions, get_method  # noqa: E402
from toppbench.methods.phase_plane import maximum_velocity_curve  # noqa: E402
from toppbench.methods.switching import BACKWARD, FORWARD, IntegrationSettings, PhaseIntegrator  # noqa: E402

DPI = 90
COLORS = {"switching": "black", "toppra": "tab:blue", "toppra-viscous": "tab:cyan", "casadi": "tab:orange",
          "switching-robust": "tab:green"}


def _branch_curve(problem, direction: int):
    integrator = PhaseIntegrator(problem, IntegrationSettings())
    start = (0.0, problem.start_path_speed) if direction == FORWARD else (1.0, problem.end_path_speed)
    branch = integrator.branch(start, direction)
    s_parts, sd_parts = [], []
    for segment in branch.segments:
        t = np.linspace(segment.t_start, segment.t_end, 200)
        distance, sd = segment.solution(t)
        s_parts.append(branch.to_s(distance))
        sd_parts.append(sd)
    return np.concatenate(s_parts) if s_parts else np.zeros(0), np.concatenate(sd_parts) if sd_parts else np.zeros(0), branch


def phase_plane(problem, file: FilePath) -> None:
    s = np.linspace(0.0, 1.0, 300)
    # Every limited quantity: torques, and joint velocities/accelerations where the robot has them.
    mvc = maximum_velocity_curve(problem.path_constraints(s), problem.constraint_limit)
    figure, axes = plt.subplots(figsize=(7, 4))
    bounded = mvc < 1e3  # above that the torque limits do not bound ṡ there
    axes.plot(s[bounded], mvc[bounded], color="red", lw=1.5, label="maximum-velocity curve")
    heights = []
    for direction, style, name in ((FORWARD, "-", "forward branch"), (BACKWARD, "--", "backward branch")):
        bs, bsd, branch = _branch_curve(problem, direction)
        heights.append(bsd.max() if bsd.size else 0.0)
        axes.plot(bs, bsd, style, color="black", lw=1.0, label=f"switching: {name}")
        for switch in branch.switches[1:]:
            if switch["kind"] in ("constraint", "inertia_sign"):
                axes.plot(switch["s"], switch["path_velocity"], "o", color="black", ms=4)
        if branch.stop is not None:
            axes.plot(branch.stop.s, branch.stop.path_velocity, "x", color="red", ms=8, mew=2)
    switching = get_method("switching").solve(problem, MethodOptions())
    if switching.profile is not None:
        point = switching.details["switching_point"]
        axes.plot(point["s"], point["path_velocity"], "s", color="black", ms=6, label="switching point")
    robust = get_method("switching-robust").solve(problem, MethodOptions())
    if robust.profile is not None:
        axes.plot(robust.profile.s, robust.profile.path_velocity, "-", lw=1.2, color=COLORS["switching-robust"],
                  label="switching-robust")
        heights.append(robust.profile.path_velocity.max())
        for k, point in enumerate(robust.details.get("switching_points", [])):
            axes.plot(point["s"], point["path_velocity"], "D", ms=5, color=COLORS["switching-robust"],
                      label="switching points on the MVC" if k == 0 else None)
    for method, grid in (("toppra", 100), ("casadi", 100)):
        if method == "toppra" and problem.robot.has_viscous_friction:
            method = "toppra-viscous"
        solution = get_method(method).solve(problem, MethodOptions(grid=grid))
        if solution.profile is not None:
            axes.plot(solution.profile.s, solution.profile.path_velocity, ".", ms=2.5, color=COLORS[method],
                      label=f"{method} N={grid}")
            heights.append(solution.profile.path_velocity.max())
    axes.set_ylim(0, 1.3 * max(max(heights), 1e-9))
    axes.set_xlabel("path position s")
    axes.set_ylabel("path speed ṡ (1/s)")
    axes.set_title(f"Phase plane: {problem.name} ({problem.robot.name}, {problem.dof} DOF)")
    axes.legend(fontsize=7, loc="upper right")
    figure.tight_layout()
    figure.savefig(file, dpi=DPI)
    plt.close(figure)


def transients(problem, file: FilePath) -> None:
    """Torques over time normalised by their limits, and s(t), ṡ(t): the paper's transients."""
    solution = get_method("switching").solve(problem, MethodOptions())
    label = "switching"
    if solution.profile is None:
        method = "toppra-viscous" if problem.robot.has_viscous_friction else "toppra"
        solution = get_method(method).solve(problem, MethodOptions(grid=1000))
        label = f"{method} N=1000"
    law = solution.profile.time_law()
    trajectory = joint_trajectory(problem, law, law.uniform_times(count=2000))
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ratio = trajectory.tau / problem.torque_limit
    for j, joint in enumerate(problem.robot.joint_names):
        top.plot(trajectory.t, ratio[:, j], lw=1, label=joint)
    top.axhspan(-1, 1, color="grey", alpha=0.12)
    top.axhline(1, color="grey", lw=0.8)
    top.axhline(-1, color="grey", lw=0.8)
    for row in solution.details.get("determining_joint", []):
        times = np.interp([row["s_from"], row["s_to"]], trajectory.s, trajectory.t)
        top.annotate(row["joint"], (times.mean(), 1.05 * row["sign"]), ha="center", fontsize=7)
    top.set_ylabel("τ / τmax")
    top.set_title(f"Joint torques and transients: {problem.name} ({label})")
    top.legend(fontsize=7, ncol=4)
    bottom.plot(trajectory.t, trajectory.s, label="s(t)")
    bottom.plot(trajectory.t, trajectory.path_velocity / max(trajectory.path_velocity.max(), 1e-12), label="ṡ(t) / max ṡ")
    bottom.set_xlabel("time t (s)")
    bottom.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(file, dpi=DPI)
    plt.close(figure)


def accuracy_vs_cost(rows: pd.DataFrame, file: FilePath) -> None:
    verified = rows[rows["verified"].astype(bool)]
    figure, (left, right) = plt.subplots(1, 2, figsize=(9, 4))
    for (method, grid), group in verified.groupby(["method", "grid"]):
        cpu = float(group["solve_s"].median())
        gap = float(group["gap"].abs().median())
        violation = float(group["max_torque_violation"].median())
        marker = "o" if not grid else ("s" if int(grid) < 500 else "D")
        color = COLORS.get(method, "grey")
        if math.isfinite(gap):
            # Exact methods sit at round-off; show them on a floor rather than at 1e-16.
            left.loglog(cpu, max(gap, 1e-10), marker, color=color, label=_label(method, grid))
        right.loglog(cpu, max(violation, 1e-12), marker, color=color, label=_label(method, grid))
    left.set_xlabel("median solve CPU (s)")
    left.set_ylabel("median |gap| to the reference (floor 1e-10)")
    right.set_xlabel("median solve CPU (s)")
    right.set_ylabel("median verified torque violation")
    left.set_title("Accuracy against cost (verified answers)")
    right.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(file, dpi=DPI)
    plt.close(figure)


def performance_profile(rows: pd.DataFrame, timeout: float, file: FilePath) -> None:
    rows = rows[rows["repeat"] == 0].copy()
    rows["label"] = [_label(m, g) for m, g in zip(rows["method"], rows["grid"])]
    rows["cost"] = np.where(rows["verified"].astype(bool), rows["solve_s"].astype(float), np.inf)
    table = rows.pivot_table(index="problem", columns="label", values="cost", aggfunc="min")
    best = table.min(axis=1).replace(np.inf, np.nan)
    ratios = table.div(best, axis=0)
    figure, axes = plt.subplots(figsize=(7, 4))
    taus = np.logspace(0, 4, 200)
    for label in ratios.columns:
        values = ratios[label].to_numpy()
        fraction = [(values <= tau).mean() for tau in taus]
        axes.semilogx(taus, fraction, label=label, color=COLORS.get(label.split(" ")[0], None))
    axes.set_xlabel("solve CPU within τ × the best verified method")
    axes.set_ylabel("fraction of problems")
    axes.set_title("Performance profile (unverified answers never count)")
    axes.set_ylim(0, 1.02)
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(file, dpi=DPI)
    plt.close(figure)


def convergence(problem, reference: float | None, file: FilePath) -> None:
    grids = [25, 50, 100, 200, 400, 800, 1600]
    figure, axes = plt.subplots(figsize=(7, 4))
    for method in ("toppra-viscous" if problem.robot.has_viscous_friction else "toppra", "casadi"):
        durations = []
        for grid in grids:
            solution = get_method(method).solve(problem, MethodOptions(grid=grid))
            durations.append(solution.duration if solution.duration is not None else np.nan)
        durations = np.array(durations)
        if reference:
            axes.loglog(grids, np.abs(durations - reference) / reference, "o-", color=COLORS[method], label=method)
        else:
            axes.semilogx(grids, durations, "o-", color=COLORS[method], label=method)
    if reference:
        axes.loglog(grids, 1.0 / np.array(grids, dtype=float), ":", color="grey", label="1/N")
        axes.set_ylabel("|T(N) − T*| / T*")
    else:
        axes.set_ylabel("duration T(N) (s)")
    axes.set_xlabel("grid intervals N")
    axes.set_title(f"Convergence with the grid: {problem.name}" + ("" if reference else " (no confirmed reference)"))
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(file, dpi=DPI)
    plt.close(figure)


def write_plots(suite: Suite, results: FilePath | str | None = None) -> list[FilePath]:
    """Draw the figures into ``<results>/<suite>/plots/`` (holding the folder's lock); their paths.

    Raises
    ------
    FolderError
        The folder cannot be written or is held by a run.
    """
    with locked_folder(results_dir(suite, results)) as directory:
        return _write_plots(suite, directory)


def _write_plots(suite: Suite, directory: FilePath) -> list[FilePath]:
    plots = directory / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    references = ReferenceTable(directory / "reference.csv")
    rows = load_rows(directory / "results.csv")
    files = []
    by_name = {p.name: p for p in suite.problems}
    representative = [name for name in ("pendulum_swing", "planar_2r_mvc", "pendulum_viscous", "ur5-s0-rigid",
                                        "panda-s0-urdf_velocity")
                      if name in by_name] or [suite.problems[0].name]

    def problem(name):
        p = by_name[name]
        return problem_of({"problem": p.name, "spec": p.spec, "base_dir": p.base_dir})

    for name in representative:
        files.append(plots / f"phase_plane_{file_stem(name)}.png")
        phase_plane(problem(name), files[-1])
    files.append(plots / f"transients_{file_stem(representative[0])}.png")
    transients(problem(representative[0]), files[-1])
    convergence_problem = next((n for n in ("planar_2r-s0-rigid", "pendulum_swing") if n in by_name), representative[0])
    files.append(plots / f"convergence_{file_stem(convergence_problem)}.png")
    convergence(problem(convergence_problem), references.duration(convergence_problem), files[-1])
    if not rows.empty:
        rows = with_references(rows, references)
        files.append(plots / "accuracy_vs_cost.png")
        accuracy_vs_cost(rows, files[-1])
        files.append(plots / "performance_profile.png")
        performance_profile(rows, suite.timeout, files[-1])
    return files
