"""Figures of a suite's results, as PNG under ``results/<suite>/plots/``.

Everything is drawn from stored results: ``results.csv``, ``reference.csv`` and the profiles the
runner stored under ``profiles/`` (:mod:`toppbench.profile_store`). No method is called here;
torques are recomputed from a stored profile by inverse dynamics, as the verifier does. Every
legend sits outside the axes, and every title says what the figure shows.

Nothing here shows a window: figures are drawn on matplotlib's Agg canvas and saved.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from toppbench.case import problem_of  # noqa: E402
from toppbench.folder import locked_folder  # noqa: E402
from toppbench.methods.solution import Profile  # noqa: E402
from toppbench.names import file_stem  # noqa: E402
from toppbench.profile_store import ProfileFileError, load_case_profile, profile_file  # noqa: E402
from toppbench.reference import ReferenceTable  # noqa: E402
from toppbench.report import common_problems, compared_methods, labelled, method_label, with_references  # noqa: E402
from toppbench.results import load_rows  # noqa: E402
from toppbench.robots.problem import PathProblem  # noqa: E402
from toppbench.runner import results_dir  # noqa: E402
from toppbench.suite import Suite  # noqa: E402
from toppbench.verify import joint_trajectory  # noqa: E402

DPI = 90
COLORS = {"switching": "black", "toppra": "tab:blue", "toppra-viscous": "tab:cyan", "casadi": "tab:orange",
          "switching-robust": "tab:green", "drake-toppra": "tab:red", "toppra-cpp": "tab:purple"}
# One line style per grid size class, so N = 100 and N = 1000 of one method differ.
GRID_STYLES = {"": "-", "coarse": ":", "fine": "--"}
COARSE_GRID = 500
REPRESENTATIVE = ("pendulum_swing", "planar_2r_mvc", "pendulum_viscous", "ur5-s0-rigid", "panda-s0-urdf_velocity")
JOINT_SAMPLES = 800
MVC_CUTOFF = 1e6  # above this the limits do not bound ṡ there


class PlotError(ValueError):
    """A plot request naming something the results do not have."""


@dataclass(frozen=True)
class StoredAnswer:
    """One case's stored profile, with the method and grid that produced it."""

    method: str
    grid: str
    profile: Profile
    switching_points: np.ndarray
    """(s, ṡ) switching points the method reported, shape (P, 2)."""
    verified: bool | None = None

    @property
    def label(self) -> str:
        return method_label(self.method, self.grid)


def _grid_class(grid: str) -> str:
    return "" if not grid else ("coarse" if int(grid) < COARSE_GRID else "fine")


def _style(method: str, grid: str) -> dict:
    return {"color": COLORS.get(method, "grey"), "linestyle": GRID_STYLES[_grid_class(grid)]}


def _outside_legend(axes, **options) -> None:
    handles, labels = axes.get_legend_handles_labels()
    if handles:
        axes.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                    **options)


def _save(figure, file: str | FilePath) -> None:
    figure.savefig(file, dpi=DPI, bbox_inches="tight")
    plt.close(figure)


# --------------------------------------------------------------------------- adapters
def maximum_velocity_curve(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """The MVC of every limited quantity at ``s``, shape (M,) (inf where unbounded).

    A local adapter: the phase-plane engine's modules are being restructured; only this line
    knows where the MVC lives.
    """
    from toppbench.methods.phase_plane.mvc import maximum_velocity_curve as engine_mvc

    return engine_mvc(problem.path_constraints(s), problem.constraint_limit)


def stored_answers(directory: FilePath, rows: pd.DataFrame, problem: str) -> list[StoredAnswer]:
    """The stored profiles of ``problem`` (repeat 0), in the rows' method × grid order.

    A profile file that cannot be read back (truncated, not a regular file, missing arrays)
    costs only its own curve: one line on stderr says which and why.
    """
    answers = []
    own = rows[(rows["problem"] == problem) & (rows["repeat"] == 0)]
    for row in own.itertuples(index=False):
        try:
            stored = load_case_profile(directory, problem, row.method, row.grid)
        except ProfileFileError as error:
            file = profile_file(directory, problem, row.method, row.grid)
            sys.stderr.write(f"toppbench: plot: {file}: {error}; {problem} is drawn without {row.method}"
                             f"{' N=' + row.grid if row.grid else ''}\n")
            continue
        if stored is not None:
            answers.append(StoredAnswer(row.method, row.grid, stored[0], stored[1], bool(row.verified)))
    return answers


# --------------------------------------------------------------------------- phase plane
def draw_phase_plane(axes, problem: PathProblem, answers: Sequence[StoredAnswer]) -> None:
    """The MVC and every answer's ṡ(s) on ``axes``."""
    s = np.linspace(0.0, 1.0, 400)
    mvc = maximum_velocity_curve(problem, s)
    peaks = [float(a.profile.path_velocity.max()) for a in answers] or [1.0]
    top = 1.3 * max(peaks)
    bounded = np.isfinite(mvc) & (mvc < MVC_CUTOFF)
    if bounded.any():
        lowest = float(mvc[bounded].min())
        # Show the MVC where it binds; keep the profiles readable when it is far above them.
        top = max(top, min(1.1 * lowest, 3.0 * max(peaks)))
        above = lowest > top
        # On top (thin), so it shows where a profile rides along it.
        axes.plot(s[bounded], np.minimum(mvc[bounded], 10 * top), color="red", lw=1.1, zorder=7,
                  label="maximum-velocity curve" + (f" (above the axis; lowest {lowest:.3g})" if above else ""))
    else:
        axes.plot([], [], color="red", lw=1.5, label="maximum-velocity curve: unbounded on this path")
    exact = [a for a in answers if not a.grid]
    grids = sorted((a for a in answers if a.grid), key=lambda a: (int(a.grid), a.method))
    markers = {"casadi": ("o", 5, "none"), "toppra": (".", 4, None), "toppra-viscous": ("x", 4, None),
               "drake-toppra": ("+", 5, None), "toppra-cpp": ("1", 5, None)}
    for order, answer in enumerate(exact):
        axes.plot(answer.profile.s, answer.profile.path_velocity, lw=2.2 - 0.8 * order, zorder=3 + order,
                  label=answer.label + ("" if answer.verified else " (rejected)"), **_style(answer.method, ""))
    for answer in grids:
        style = _style(answer.method, answer.grid)
        text = answer.label + ("" if answer.verified else " (rejected)")
        if _grid_class(answer.grid) == "coarse":
            marker, size, face = markers.get(answer.method, ("+", 4, None))
            axes.plot(answer.profile.s, answer.profile.path_velocity, marker, ms=size, color=style["color"],
                      markerfacecolor=face if face else style["color"], zorder=6, label=text)
        else:
            axes.plot(answer.profile.s, answer.profile.path_velocity, lw=0.9, zorder=5, label=text, **style)
    symbols = {"switching": "s", "switching-robust": "D"}
    for answer in exact:
        if answer.switching_points.size:
            axes.plot(answer.switching_points[:, 0], answer.switching_points[:, 1], symbols.get(answer.method, "^"),
                      ms=5, color=COLORS.get(answer.method, "grey"), markerfacecolor="white", zorder=8,
                      label=f"{answer.label}: switching points")
    axes.set_ylim(0.0, top)
    axes.set_xlim(0.0, 1.0)
    axes.set_xlabel("path position s")
    axes.set_ylabel("path speed ṡ (1/s)")


def phase_plane(problem: PathProblem, answers: Sequence[StoredAnswer], file: FilePath) -> None:
    figure, axes = plt.subplots(figsize=(7.5, 4))
    draw_phase_plane(axes, problem, answers)
    what = ("every method's ṡ(s) against the maximum-velocity curve" if answers
            else "no stored profile (no method answered)")
    axes.set_title(f"Phase plane of {problem.name} ({problem.robot.name}, {problem.dof} DOF): {what}", fontsize=9)
    _outside_legend(axes)
    _save(figure, file)


# --------------------------------------------------------------------------- joints
def _joint_ratios(problem: PathProblem, profile: Profile) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Times (M,), τ/τmax (M, n) and q̇/q̇max (M, n) or None without velocity limits."""
    law = profile.time_law()
    trajectory = joint_trajectory(problem, law, law.uniform_times(count=JOINT_SAMPLES))
    torque = trajectory.tau / problem.torque_limit
    limit = problem.robot.velocity_limit
    return trajectory.t, torque, None if limit is None else trajectory.dq / limit


def _joint_answers(answers: Sequence[StoredAnswer]) -> list[StoredAnswer]:
    """One answer per method: its finest grid (integration methods as they are)."""
    chosen: dict[str, StoredAnswer] = {}
    for answer in answers:
        best = chosen.get(answer.method)
        if best is None or (answer.grid and best.grid and int(answer.grid) > int(best.grid)):
            chosen[answer.method] = answer
    return [chosen[m] for m in sorted(chosen)]


def _determining(answers: Sequence[StoredAnswer]) -> StoredAnswer | None:
    """The answer whose determining joint is marked: a verified exact one first."""
    ranked = sorted(answers, key=lambda a: (not a.verified, bool(a.grid), a.method != "switching-robust", a.method))
    return ranked[0] if ranked else None


def draw_joints(axes_grid: np.ndarray, problem: PathProblem, answers: Sequence[StoredAnswer]) -> str:
    """τ_j/τmax_j (column 0) and q̇_j/q̇max_j (column 1, if limited) per joint (rows) on
    ``axes_grid`` of shape (n, 1 or 2). Returns the label of the answer whose determining
    joint is shaded."""
    names = problem.robot.joint_names
    marked = _determining(answers)
    marked_label = ""
    for answer in answers:
        try:
            times, torque, velocity = _joint_ratios(problem, answer.profile)
        except ValueError:
            continue
        for j in range(problem.dof):
            axes_grid[j, 0].plot(times, torque[:, j], lw=1.0, label=answer.label, **_style(answer.method, answer.grid))
            if velocity is not None and axes_grid.shape[1] > 1:
                axes_grid[j, 1].plot(times, velocity[:, j], lw=1.0, label=answer.label,
                                     **_style(answer.method, answer.grid))
        if answer is marked:
            marked_label = answer.label
            ratio = np.abs(torque) if velocity is None else np.maximum(np.abs(torque), np.abs(velocity))
            winner = np.argmax(ratio, axis=1)
            for j in range(problem.dof):
                active = winner == j
                for column in range(axes_grid.shape[1]):
                    axes_grid[j, column].fill_between(times, -1.15, 1.15, where=active, color="0.88", step="mid",
                                                      zorder=0, label="determining joint" if j == 0 else None)
    for j in range(problem.dof):
        for column in range(axes_grid.shape[1]):
            axes = axes_grid[j, column]
            axes.axhline(1.0, color="red", lw=0.6)
            axes.axhline(-1.0, color="red", lw=0.6)
            axes.set_ylim(-1.15, 1.15)
            axes.tick_params(labelsize=7)
        axes_grid[j, 0].set_ylabel(f"{names[j]}\nτ/τmax", fontsize=7)
        if axes_grid.shape[1] > 1:
            axes_grid[j, 1].set_ylabel("q̇/q̇max", fontsize=7)
    for column in range(axes_grid.shape[1]):
        axes_grid[-1, column].set_xlabel("time t (s)")
    return marked_label


def joints_figure(problem: PathProblem, answers: Sequence[StoredAnswer], file: FilePath) -> None:
    columns = 2 if problem.robot.velocity_limit is not None else 1
    figure, axes_grid = plt.subplots(problem.dof, columns, figsize=(6 + 3 * (columns - 1), 1.2 * problem.dof + 1.4),
                                     sharex=True, squeeze=False)
    chosen = _joint_answers(answers)
    marked = draw_joints(axes_grid, problem, chosen)
    what = "τ_j/τmax_j" + (" and q̇_j/q̇max_j" if columns == 2 else "")
    title = f"Per joint {what} over time: {problem.name} ({problem.robot.name}, {problem.dof} DOF)"
    title += f"\nshaded: the joint nearest its limit (determining) for {marked}" if marked else "\nno stored profile"
    figure.suptitle(title, fontsize=9)
    figure.subplots_adjust(top=1.0 - 0.75 / figure.get_figheight(), hspace=0.25)
    _outside_legend(axes_grid[0, -1])
    _save(figure, file)


def solve_figure(problem: PathProblem, answer: StoredAnswer, file: str | FilePath) -> None:
    """One solve: its phase plane (left) and per-joint torque ratios (right), one PNG."""
    columns = 2 if problem.robot.velocity_limit is not None else 1
    figure = plt.figure(figsize=(8 + 3 * columns, max(4.0, 1.1 * problem.dof + 1.4)))
    grid = figure.add_gridspec(problem.dof, 1 + columns, width_ratios=[1.6] + [1.0] * columns)
    plane = figure.add_subplot(grid[:, 0])
    draw_phase_plane(plane, problem, [answer])
    plane.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    axes_grid = np.array([[figure.add_subplot(grid[j, 1 + c]) for c in range(columns)] for j in range(problem.dof)])
    draw_joints(axes_grid, problem, [answer])
    figure.suptitle(f"{answer.label} on {problem.name}: phase plane against the MVC (left), per joint τ/τmax"
                    + (" and q̇/q̇max" if columns == 2 else "") + " over time (right, shaded: determining joint)",
                    fontsize=9)
    _save(figure, file)


# --------------------------------------------------------------------------- from the rows
def accuracy_vs_cost(rows: pd.DataFrame, file: FilePath) -> None:
    """Median solve CPU against median feasible gap (left) and median |gap| (right), each over
    the problems every plotted method answered."""
    rows = labelled(rows)
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for axes, column, value, floor in ((left, "feasible", "feasible_gap", 1e-10), (right, "verified", "gap", 1e-10)):
        methods = compared_methods(rows, column)
        problems = common_problems(rows, methods, column)
        subset = rows[(rows["repeat"] == 0) & rows["problem"].isin(problems) & rows["label"].isin(methods)]
        for label, group in subset.groupby("label", sort=True):
            method, grid = group["method"].iloc[0], group["grid"].iloc[0]
            cpu = float(group["solve_s"].astype(float).median())
            gap = float(group[value].astype(float).abs().median())
            if not (math.isfinite(cpu) and math.isfinite(gap)):
                continue
            marker = "o" if not grid else ("s" if int(grid) < COARSE_GRID else "D")
            # Exact methods sit at round-off; show them on a floor rather than at 1e-16.
            axes.loglog(max(cpu, 1e-6), max(gap, floor), marker, color=COLORS.get(method, "grey"), label=label,
                        markerfacecolor="none" if grid and int(grid) < COARSE_GRID else None)
        what = "feasible gap (slowed until accepted)" if column == "feasible" else "|gap| of verified answers"
        axes.set_title(f"Median {what} vs CPU\nover the {len(problems)} problems all {len(methods)} methods answered",
                       fontsize=9)
        axes.set_xlabel("median solve CPU (s)")
        axes.set_ylabel(f"median {what} (floor {floor:g})", fontsize=8)
    _outside_legend(right)
    _save(figure, file)


def performance_profile(rows: pd.DataFrame, timeout: float, file: FilePath) -> None:
    rows = labelled(rows)
    rows = rows[rows["repeat"] == 0]
    rows = rows.assign(cost=np.where(rows["verified"], rows["solve_s"].astype(float), np.inf))
    table = rows.pivot_table(index="problem", columns="label", values="cost", aggfunc="min")
    best = table.min(axis=1).replace(np.inf, np.nan)
    ratios = table.div(best, axis=0)
    finite = ratios.to_numpy()[np.isfinite(ratios.to_numpy())]
    right = max(10.0, 1.5 * float(finite.max())) if finite.size else 10.0
    figure, axes = plt.subplots(figsize=(7.5, 4))
    taus = np.logspace(0, math.log10(right), 300)
    for label in ratios.columns:
        method, grid = rows.loc[rows["label"] == label, ["method", "grid"]].iloc[0]
        values = ratios[label].to_numpy()
        fraction = [(values <= tau).mean() for tau in taus]
        axes.semilogx(taus, fraction, label=label, lw=1.4, **_style(method, grid))
    axes.set_xlim(1.0, right)
    axes.set_xlabel("solve CPU within τ × the best verified method")
    axes.set_ylabel("fraction of problems")
    axes.set_title(f"Performance profile over {len(ratios)} problems: fraction solved (verified) within τ × the"
                   " fastest", fontsize=9)
    axes.set_ylim(0, 1.02)
    _outside_legend(axes)
    _save(figure, file)


def convergence(rows: pd.DataFrame, file: FilePath) -> None:
    """|T(N) − T*|/T* against the grid for each grid method, over the problems with a reference."""
    rows = labelled(rows)
    rows = rows[(rows["repeat"] == 0) & (rows["grid"] != "") & np.isfinite(rows["gap"].astype(float))]
    figure, axes = plt.subplots(figsize=(7.5, 4))
    grids_seen: set[int] = set()
    for method, group in rows.groupby("method", sort=True):
        for _, problem_rows in group.groupby("problem", sort=True):
            ordered = problem_rows.assign(n=problem_rows["grid"].astype(int)).sort_values("n")
            axes.loglog(ordered["n"], ordered["gap"].abs(), lw=0.4, alpha=0.35, color=COLORS.get(method, "grey"))
        medians = group.assign(n=group["grid"].astype(int)).groupby("n")["gap"].apply(lambda g: g.abs().median())
        grids_seen |= set(medians.index)
        # Methods that give the same durations overlap: distinct markers and widths keep each visible.
        order = sorted(rows["method"].unique()).index(method)
        axes.loglog(medians.index, medians.to_numpy(), "os^vD"[order % 5] + "-", lw=3.0 - 0.7 * (order % 3),
                    ms=9 - 2 * (order % 3), color=COLORS.get(method, "grey"), markerfacecolor="none",
                    label=f"{method} (median over {group['problem'].nunique()} problems)")
    if grids_seen:
        n = np.array(sorted(grids_seen), dtype=float)
        axes.loglog(n, 1.0 / n, ":", color="grey", label="1/N")
    axes.set_xlabel("grid intervals N")
    axes.set_ylabel("|T(N) − T*| / T*")
    axes.set_title("Convergence with the grid: duration error against confirmed references (thin: each problem)",
                   fontsize=9)
    _outside_legend(axes)
    _save(figure, file)


# --------------------------------------------------------------------------- driver
def chosen_problems(suite: Suite, names: Sequence[str] | None = None) -> list[str]:
    """The problems to draw: ``names`` (each must be in the suite), else the representative
    ones present, else the first problem and the first multi-joint one."""
    valid = [p.name for p in suite.problems]
    if names:
        unknown = [n for n in names if n not in valid]
        if unknown:
            shown = ", ".join(valid[:20]) + (", ..." if len(valid) > 20 else "")
            raise PlotError(f"--problem: {', '.join(map(repr, unknown))} not in suite {suite.name} "
                            f"(its problems: {shown})")
        return list(dict.fromkeys(names))
    present = [n for n in REPRESENTATIVE if n in valid]
    if present:
        return present
    if not valid:
        return []
    multi = next((p.name for p in suite.problems[1:] if _problem(p).dof > 1), None)
    return [valid[0]] + ([multi] if multi else [])


def _problem(entry) -> PathProblem:
    return problem_of({"problem": entry.name, "spec": entry.spec, "base_dir": entry.base_dir})


def write_plots(suite: Suite, results: FilePath | str | None = None,
                problems: Sequence[str] | None = None) -> list[FilePath]:
    """Every figure of ``suite`` from its stored results into ``<results>/<suite>/plots/`` (holding
    the folder's lock); ``problems`` chooses the per-problem ones. Returns their paths.

    Raises
    ------
    FolderError
        The folder cannot be written or is held by a run.
    """
    with locked_folder(results_dir(suite, results)) as directory:
        return _write_plots(suite, directory, problems)


def _write_plots(suite: Suite, directory: FilePath, problems: Sequence[str] | None) -> list[FilePath]:
    plots = directory / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    references = ReferenceTable(directory / "reference.csv")
    rows = load_rows(directory / "results.csv")
    names = chosen_problems(suite, problems)
    by_name = {p.name: p for p in suite.problems}
    files = []
    for name in names:
        problem = _problem(by_name[name])
        answers = stored_answers(directory, rows, name)
        files.append(plots / f"phase_plane_{file_stem(name)}.png")
        phase_plane(problem, answers, files[-1])
        files.append(plots / f"joints_{file_stem(name)}.png")
        joints_figure(problem, answers, files[-1])
    if not rows.empty:
        rows = with_references(rows, references)
        files.append(plots / "accuracy_vs_cost.png")
        accuracy_vs_cost(rows, files[-1])
        files.append(plots / "performance_profile.png")
        performance_profile(rows, suite.timeout, files[-1])
        files.append(plots / "convergence.png")
        convergence(rows, files[-1])
    return files
