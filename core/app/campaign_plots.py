"""A campaign's PNG plots (matplotlib, headless): the top view of every series over the basin
and dock as the paper's fig. 7 (truth solid, estimate dashed), success per waypoint and depth,
the docking times, and the estimate's error along each series."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # no display: files only

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

PLOTS = ("trajectories.png", "success.png", "docking_times.png", "errors.png")
LEGEND_SERIES = 6  # a legend entry per series only while the legend stays readable
VIEW_MARGIN = 0.25  # the top view shows the basin and this share of its size around it
ERROR_FLOOR_M = 1e-3  # the error plot's log axis starts at a millimetre


def plot_all(rep: dict[str, Any], tracks: dict[int, list], out: Path) -> list[Path]:
    """Write the four plots into ``out``; returns their paths."""
    from icedock.sim.scenario import load_scenario

    scenario = load_scenario("basin")
    paths = [out / name for name in PLOTS]
    fig = top_view(tracks, scenario)
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    _success(rep, paths[1])
    _docking_times(rep, paths[2])
    _errors(tracks, paths[3])
    return paths


def top_view(tracks: dict[int, list], scenario: Any) -> Any:
    """The top view of every series (truth solid, estimate dashed) over the basin, as a figure."""
    fig, ax = plt.subplots(figsize=(7, 7))
    b = scenario.basin
    ax.add_patch(
        plt.Rectangle(
            (-b.width / 2, -b.length / 2), b.width, b.length, fill=False, color="0.5", lw=1.5
        )
    )
    named = len(tracks) <= LEGEND_SERIES
    # The view is the basin and a margin: an estimate that diverged kilometres away would
    # otherwise shrink every other series to a dot. The title counts those that leave it.
    half_e, half_n = (1 + VIEW_MARGIN) * b.width / 2, (1 + VIEW_MARGIN) * b.length / 2
    leaving = 0
    for k, (index, track) in enumerate(sorted(tracks.items())):
        t = np.asarray(track, float).reshape(-1, 6)
        colour = f"C{k % 10}"
        truth = f"series {index} truth" if named else ("truth, every series" if k == 0 else None)
        estimate = None if named or k else "estimate, every series"
        # east to the right, north up, as a chart
        ax.plot(t[:, 2], t[:, 1], color=colour, lw=0.8, label=truth)
        ax.plot(t[:, 4], t[:, 3], color=colour, lw=0.8, ls="--", alpha=0.7, label=estimate)
        leaving += bool(np.any((np.abs(t[:, 4]) > half_e) | (np.abs(t[:, 3]) > half_n)))
    dock = scenario.dock
    axis = np.array([dock.to_nav([0.0, 0.0, 0.0]), dock.to_nav([2.0, 0.0, 0.0])])
    ax.plot(axis[:, 1], axis[:, 0], color="k", lw=3, label="dock (axis out)")
    ax.set_aspect("equal")
    ax.set_xlim(-half_e, half_e)
    ax.set_ylim(-half_n, half_n)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    title = "Top view: truth (solid) and estimate (dashed)"
    if leaving:
        title += f"\nthe estimates of {leaving} series leave the view"
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)
    return fig


def _success(rep: dict[str, Any], path: Path) -> None:
    places = list(rep["per_waypoint_depth"].items())
    fig, ax = plt.subplots(figsize=(max(5, 0.7 * len(places)), 4))
    rates = [100 * (r["success_rate"] or 0.0) for _, r in places]
    low = [100 * (r["success_rate"] or 0.0) - 100 * r["wilson_95"][0] for _, r in places]
    high = [100 * r["wilson_95"][1] - 100 * (r["success_rate"] or 0.0) for _, r in places]
    ax.bar(range(len(places)), rates, yerr=[low, high], capsize=3, color="C2")
    ax.set_xticks(range(len(places)), [p for p, _ in places], rotation=45, ha="right")
    ax.set_ylim(0, 105)
    ax.set_ylabel("docked (%), Wilson 95 %")
    ax.set_title("Success per waypoint and depth")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _docking_times(rep: dict[str, Any], path: Path) -> None:
    times = [s["docking_time_s"] for s in rep["sequences"] if s["docking_time_s"] is not None]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(times, bins=max(5, min(30, len(times) // 3 or 1)), color="C0")
    ax.set_xlabel("docking time, first attempt's start to docked (s)")
    ax.set_ylabel("sequences")
    ax.set_title(f"Docking times ({len(times)} docked sequences)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _errors(tracks: dict[int, list], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (index, track) in enumerate(sorted(tracks.items())):
        t = np.asarray(track, float).reshape(-1, 6)
        label = f"series {index}" if len(tracks) <= LEGEND_SERIES else None
        ax.plot(
            t[:, 0], np.maximum(t[:, 5], ERROR_FLOOR_M), color=f"C{k % 10}", lw=0.8, label=label
        )
    # log: centimetres while docking and a divergence of kilometres on the same axes
    ax.set_yscale("log")
    ax.set_xlabel("simulated time in the series (s)")
    ax.set_ylabel("|truth − estimate| (m)")
    ax.set_title(f"Estimate error along each of {len(tracks)} series")
    if 0 < len(tracks) <= LEGEND_SERIES:  # none before the first series is stored
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
