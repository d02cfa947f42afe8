"""The localization service flying missions in the basin: rendered camera, atmospheric drift,
current.

Issue 18's acceptance: after the first 10 s (the start covariance is 0.3 m / 10°) the heading
error stays ≤ 2° and the position error ≤ 0.3 m with the rendered camera, the covariance is
never repaired, and every re-anchoring is justified by a frame whose NIS lies beyond the
re-initialisation quantile.  With a 120 hPa/h ramp and a current, fig. 7 succeeds with the
position error ≤ 0.5 m throughout.  Truth is read here for evaluation only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from icedock.app.runtime import Run, RunOptions
from icedock.contracts import matrix_to_euler, wrap_angle
from icedock.estimation.updates import chi2_threshold

HERE = Path(__file__).parent
DIAMOND = HERE / "missions" / "diamond.yaml"  # the mission of issue 18, written from the docs
FIG7 = HERE.parent / "missions" / "basin_waypoints.yaml"
DRIFT = HERE / "missions" / "pressure_drift_and_current.yaml"


def fly(
    mission: Path, seed: int, camera: str, faults: Path | None = None, max_sim_time: float = 1800.0
):
    """Run a mission; return its summary and the (t, position error, heading error) series."""
    run = Run(
        RunOptions(
            mission=mission, seed=seed, camera=camera, faults=faults, max_sim_time=max_sim_time
        )
    )
    series = []

    def track(t, truth, est):
        heading = abs(wrap_angle(matrix_to_euler(truth.c_b_n)[2] - matrix_to_euler(est.c_b_n)[2]))
        series.append((t, np.linalg.norm(truth.position - est.position), np.rad2deg(heading)))

    run.evaluation.listeners.append(track)
    summary = run.execute()
    return summary, np.array(series), run.opts.localization


def check_converged_flight(summary, series, cfg, position_m: float = 0.3, heading_deg: float = 2.0):
    late = series[series[:, 0] > 10.0]
    print(
        f"after 10 s: position max {late[:, 1].max():.3f} m mean {late[:, 1].mean():.4f} m, "
        f"heading max {late[:, 2].max():.2f}°; "
        f"re-anchorings {summary['localization']['reinitializations']}, "
        f"camera rejected {summary['sensors'].get('camera', {}).get('rejected')}"
    )
    assert late[:, 1].max() <= position_m, f"position error {late[:, 1].max():.3f} m after 10 s"
    assert late[:, 2].max() <= heading_deg, f"heading error {late[:, 2].max():.2f}° after 10 s"
    loc = summary["localization"]
    assert loc["covariance_repairs"] == 0
    for r in loc["reanchorings"]:
        assert r["nis"] > chi2_threshold(cfg.markers.reinit_probability, r["dof"]), r
    # each is in the events with the frame that justified it
    events = [e for e in summary["events"] if "reanchoring" in e]
    assert [e["reanchoring"] for e in events] == list(range(1, len(loc["reanchorings"]) + 1))
    for e, r in zip(events, loc["reanchorings"]):
        assert e["dof"] == r["dof"]  # the event rounds to 3 and 2 digits, the record to 4
        assert (e["t"], e["nis"]) == (
            pytest.approx(r["t"], abs=1e-3),
            pytest.approx(r["nis"], abs=0.01),
        )


def test_short_rendered_flight_keeps_heading_and_covariance():
    """The first 25 s of issue 18's mission, rendered: before the fix the covariance went
    non-definite at 2.3 s and the gyro bias was corrupted by 2.5 s."""
    summary, series, cfg = fly(DIAMOND, 43, "render", max_sim_time=25.0)
    check_converged_flight(summary, series, cfg)
    assert summary["sensors"]["camera"]["samples"] >= 240


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(41, 46))
def test_diamond_mission_rendered(seed):
    summary, series, cfg = fly(DIAMOND, seed, "render")
    assert summary["outcome"] == "success"
    check_converged_flight(summary, series, cfg)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fig7_rendered(seed):
    summary, series, cfg = fly(FIG7, seed, "render")
    assert summary["outcome"] == "success"
    check_converged_flight(summary, series, cfg)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(21, 26))
def test_fig7_under_pressure_drift_and_current(seed):
    summary, series, _ = fly(FIG7, seed, "geometric", DRIFT)
    print(
        f"{summary['outcome']} at {summary['sim_time_s']:.0f} s, "
        f"position max {series[:, 1].max():.3f} m, "
        f"after 10 s {series[series[:, 0] > 10.0][:, 1].max():.3f} m, "
        f"re-anchorings {summary['localization']['reinitializations']}"
    )
    assert summary["outcome"] == "success"
    assert series[:, 1].max() <= 0.5, f"position error {series[:, 1].max():.3f} m"
    assert summary["localization"]["covariance_repairs"] == 0
