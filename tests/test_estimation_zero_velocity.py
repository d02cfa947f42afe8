"""Zero-velocity updates while the dock's end-stop switch holds the vehicle.

A docked vehicle has no velocity aiding of its own: the DVL is inside its blanking distance and
the tags may be hidden.  These runs have no DVL and no camera at all, only the IMU, pressure
and the switch's reports (10 Hz, 0.2 s late, 5 % lost, as ``sim/dock_contact.py`` sends them).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from icedock.contracts import CameraSample, DockContactSample, DvlSample
from icedock.estimation.config import LocalizationConfig, ZeroVelocityConfig
from scipy.stats import chi2
from synthetic_nav import Axis, NavScenario, Trajectory, generate, run_service

LATENCY, RATE, DROPOUT = 0.2, 10.0, 0.05
P0 = np.diag([0.05**2] * 3 + [np.deg2rad(0.3) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.03**2] * 3)
DOCKED = Trajectory(
    north=Axis(0.5), east=Axis(0.0), down=Axis(3.0), roll=Axis(0.0), pitch=Axis(0.0), yaw=Axis(0.0)
)


def switch_reports(seed: int, duration: float, closed) -> list[DockContactSample]:
    """The dock's reports of ``closed(t)``, as the simulated link delivers them."""
    rng = np.random.default_rng(seed)
    return [
        DockContactSample(t, t + LATENCY, closed=bool(closed(t)))
        for t in np.arange(1.0 / RATE, duration, 1.0 / RATE)
        if rng.random() >= DROPOUT
    ]


def docked_samples(run, reports) -> list:
    """The run's IMU and pressure samples (no DVL lock in the tube, no tags) and the reports."""
    kept = [s for s in run.samples if not isinstance(s, (DvlSample, CameraSample))]
    return sorted(kept + reports, key=lambda s: s.t_arrival)


def velocity_nees(result) -> np.ndarray:
    e, p = result.error[:, 6:9], result.covariance[:, 6:9, 6:9]
    return np.einsum("ki,ki->k", e, np.linalg.solve(p, e[..., None])[..., 0])


@pytest.fixture(scope="module")
def docked_run():
    return generate(31, NavScenario(duration=90.0, trajectory=DOCKED))


def test_a_held_switch_stops_the_velocity_and_position_drift(docked_run):
    """Held from the start, 30 mm/s of initial velocity error: the velocity is pinned to a few
    mm/s and stays consistent, the position stops drifting; without the switch both wander
    (the accelerometer bias is unobservable at rest with pressure alone)."""
    reports = switch_reports(1, 90.0, lambda t: True)
    err0 = np.zeros(9)
    err0[6:8] = [0.03, -0.02]
    samples = docked_samples(docked_run, reports)
    held = run_service(
        docked_run,
        LocalizationConfig(aiding="dead_reckoning"),
        P0,
        initial_error=err0,
        samples=samples,
    )
    off = LocalizationConfig(
        aiding="dead_reckoning", zero_velocity=ZeroVelocityConfig(enabled=False)
    )
    free = run_service(docked_run, off, P0, initial_error=err0, samples=samples)

    zupt = [e for e in held.events if e.sensor == "dock_contact"]
    assert zupt and all(e.accepted for e in zupt)
    assert zupt[0].t_valid >= reports[0].t_valid + ZeroVelocityConfig().hold - 1e-9
    late = held.t >= 10.0
    speed_err = np.linalg.norm(held.error[late, 6:8], axis=1)
    sigma = ZeroVelocityConfig().sigma
    assert speed_err.max() < 3.0 * sigma, speed_err.max()
    # consistent: the mean velocity NEES within the 99.9 % band of its χ²(3·K)/K
    k = int(late.sum())
    assert velocity_nees(held)[late].mean() <= chi2.ppf(0.999, 3 * k) / k
    drift_held = np.ptp(held.error[late, :2], axis=0).max()
    drift_free = np.ptp(free.error[late, :2], axis=0).max()
    assert drift_held < 0.05 and drift_free > 10.0 * drift_held, (drift_held, drift_free)
    assert not [e for e in free.events if e.sensor == "dock_contact"]
    fused_by_end = sum(r.t_arrival <= free.t[-1] + off.fusion_lag + 1e-6 for r in reports)
    assert free.service.health().rejected["dock_contact"]["disabled"] == fused_by_end


def test_reports_during_the_bounce_are_not_fused(docked_run):
    """The hull bounces on the stop at first contact, closing and opening the switch: nothing is
    fused until it has been reported closed without a break for ``hold`` s."""
    settle = 20.0
    reports = switch_reports(
        2, 40.0, lambda t: t >= settle or (15.0 < t < settle - 0.15 and round(10.0 * t) % 3)
    )
    result = run_service(
        docked_run,
        LocalizationConfig(aiding="dead_reckoning"),
        P0,
        samples=docked_samples(docked_run, reports),
    )
    zupt = [e.t_valid for e in result.events if e.sensor == "dock_contact"]
    assert zupt and min(zupt) >= settle + ZeroVelocityConfig().hold - 1e-9


@dataclass(frozen=True)
class BackingOut:
    """Pressed on the stop until ``t0``, then backing out at ``accel`` m/s² (south, level):
    the trajectory interface of :class:`synthetic_nav.Trajectory`."""

    t0: float
    accel: float = 0.5

    def position(self, t, order=0) -> np.ndarray:
        t = np.asarray(t, float)
        s = np.clip(t - self.t0, 0.0, None)
        north = [0.5 - 0.5 * self.accel * s**2, -self.accel * s, -self.accel * (s > 0.0)][order]
        return np.stack([north, np.zeros_like(t), np.full_like(t, 3.0 if order == 0 else 0.0)], -1)

    def attitude(self, t) -> np.ndarray:
        return np.repeat(np.eye(3)[None], len(np.atleast_1d(t)), axis=0)

    def body_rate(self, t) -> np.ndarray:
        return np.zeros((len(np.atleast_1d(t)), 3))


def test_the_last_closed_report_is_fused_at_its_own_time():
    """The switch opens as the vehicle backs out at 0.5 m/s²; its last "closed" report arrives
    0.2 s later, when the vehicle already moves at 0.1 m/s.  Fused at its time of validity
    through the velocity buffer it agrees with the motion (accepted, and the velocity stays
    consistent); taken as current it is refused by the gate."""
    t0 = 30.0
    run = generate(32, NavScenario(duration=t0 + 3.0, trajectory=BackingOut(t0)))
    reports = switch_reports(3, t0 + 3.0, lambda t: t <= t0)
    samples = docked_samples(run, reports)
    cfg = LocalizationConfig(aiding="dead_reckoning")
    result = run_service(run, cfg, P0, epoch=0.1, samples=samples)
    last = max((e for e in result.events if e.sensor == "dock_contact"), key=lambda e: e.t_valid)
    assert last.accepted and last.t_valid == pytest.approx(t0, abs=0.1)
    after = (result.t > t0 + 0.3) & (result.t < t0 + 1.0)
    assert velocity_nees(result)[after].max() < chi2.ppf(0.999, 3)

    as_current = [
        replace(s, t_valid=s.t_arrival) if isinstance(s, DockContactSample) else s for s in samples
    ]
    naive = run_service(run, cfg, P0, epoch=0.1, samples=as_current)
    last_naive = max(
        (e for e in naive.events if e.sensor == "dock_contact"), key=lambda e: e.t_valid
    )
    assert not last_naive.accepted and last_naive.reason == "chi2"


def test_bad_reports_are_counted_not_fused(docked_run):
    good = switch_reports(4, 10.0, lambda t: True)
    bad = [
        DockContactSample(float("nan"), 5.0, closed=True),
        DockContactSample(1.0, 8.0, closed=True),  # older than a report already fused
        DockContactSample(10.05, 13.0, closed=True),  # 3 s late: before the velocity buffer
    ]
    result = run_service(
        docked_run,
        LocalizationConfig(aiding="dead_reckoning"),
        P0,
        samples=docked_samples(docked_run, good + bad),
    )
    rejected = result.service.health().rejected["dock_contact"]
    assert rejected["invalid_time"] == 1
    assert rejected["stale"] == 1
    assert rejected["too_old"] == 1


def test_a_filter_sure_of_a_wrong_velocity_is_stopped_by_consensus(docked_run):
    """0.3 m/s of velocity error the filter believes to 1 mm/s (its accelerometer bias grows
    that to 0.02 m/s by the first report, a second in): the gate refuses the switch's zero, but
    a hull pressed on a fixed stop is still, so the first report through the gate after
    refusals (or the ``consensus_count``-th refused) releases the velocity, and it is
    corrected, not explained as a tilt."""
    p0 = P0.copy()
    p0[6:9, 6:9] = np.eye(3) * 0.001**2
    err0 = np.zeros(9)
    err0[6] = 0.3
    result = run_service(
        docked_run,
        LocalizationConfig(aiding="dead_reckoning"),
        p0,
        initial_error=err0,
        samples=docked_samples(docked_run, switch_reports(5, 90.0, lambda t: True)),
    )
    zupt = [e for e in result.events if e.sensor == "dock_contact"]
    first = next(i for i, e in enumerate(zupt) if e.accepted)
    assert 1 <= first < ZeroVelocityConfig().consensus_count
    assert zupt[first].reason == "consensus" and all(e.accepted for e in zupt[first:])
    late = result.t >= 10.0
    assert np.linalg.norm(result.error[late, 6:9], axis=1).max() < 3.0 * ZeroVelocityConfig().sigma
