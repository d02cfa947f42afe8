"""Delayed USBL: buffer, delay compensation, and the outlier gate with its consensus fallback."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from icedock.contracts import UsblSample
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.consensus import PositionConsensus
from icedock.estimation.delay import DisplacementBuffer
from synthetic_nav import NavScenario, generate, hover_near_dock, run_service

P_SMALL = np.diag(
    [0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3
)


def test_buffer_interpolates_and_forgets():
    buf = DisplacementBuffer(duration=1.0, rate=10.0)
    buf.reset(0.0)
    for k in range(1, 31):
        buf.push(0.1 * k, np.array([0.1, -0.2]))  # 1 m/s north, 2 m/s west
    assert np.allclose(buf.at(2.55), [2.55, -5.1])
    assert np.allclose(buf.at(3.0), buf.total)
    assert buf.at(1.0) is None  # older than the buffer (1 s × 1.25 margin)


def test_consensus_needs_agreeing_fixes():
    gate = PositionConsensus(count=3, window=10.0, probability=0.999)
    r = np.eye(2) * 0.09
    for k in range(2):
        gate.add(float(k), np.array([5.0 + k, 0.0]), r, np.array([float(k), 0.0]))  # moving 1 m/s
        assert not gate.agree(float(k))
    gate.add(2.0, np.array([7.0, 0.0]), r, np.array([2.0, 0.0]))
    assert gate.agree(2.0)
    gate.add(3.0, np.array([28.0, 0.0]), r, np.array([3.0, 0.0]))  # a 20 m outlier breaks it
    assert not gate.agree(3.0)


def horizontal_error(result, t_from: float) -> np.ndarray:
    return np.linalg.norm(result.error[result.t >= t_from, :2], axis=1)


def test_delay_compensation_beats_treating_fixes_as_current():
    """1–3 s delays at ~0.45 m/s: compensated error ≥ 3× lower than the same fixes taken as
    current."""
    run = generate(21, NavScenario(duration=80.0, trajectory=hover_near_dock(speed_scale=3.0)))
    p0 = P_SMALL.copy()
    p0[:2, :2] = np.eye(2) * 3.0**2
    err0 = np.zeros(9)
    err0[:2] = [3.0, -2.0]
    cfg = LocalizationConfig(aiding="usbl")
    as_current = [
        replace(s, t_valid=s.t_arrival) if isinstance(s, UsblSample) else s for s in run.samples
    ]
    good = run_service(run, cfg, p0, initial_error=err0)
    naive = run_service(run, cfg, p0, initial_error=err0, samples=as_current)
    rms_good = np.sqrt(np.mean(horizontal_error(good, 20.0) ** 2))
    rms_naive = np.sqrt(np.mean(horizontal_error(naive, 20.0) ** 2))
    assert rms_good * 3.0 <= rms_naive, (rms_good, rms_naive)


def test_large_correction_after_dead_reckoning_accepted_outlier_rejected():
    """120 s of dead reckoning 5 m off (the filter believes 10 cm), then USBL with a 20 m
    outlier."""
    run = generate(22, NavScenario(duration=140.0, usbl_delay=(1.0, 2.0)))
    samples = []
    for s in run.samples:
        if isinstance(s, UsblSample):
            if s.t_valid < 120.0:
                continue
            if s.t_valid == 130.0:
                s = replace(s, position=s.position + np.array([12.0, 16.0]))  # 20 m
        samples.append(s)
    err0 = np.zeros(9)
    err0[:2] = [3.0, 4.0]  # 5 m
    result = run_service(
        run, LocalizationConfig(aiding="usbl"), P_SMALL, initial_error=err0, samples=samples
    )
    assert np.all(horizontal_error(result, 0.0)[result.t < 119.0] > 4.0)  # still lost before USBL
    events = [e for e in result.events if e.sensor == "usbl"]
    accepted = [e for e in events if e.accepted]
    assert accepted and accepted[0].reason == "consensus" and accepted[0].t_valid <= 123.0
    outlier = [e for e in events if e.t_valid == 130.0]
    assert len(outlier) == 1 and not outlier[0].accepted
    assert np.all(horizontal_error(result, 126.0) < 0.5)
    assert (
        result.service.health().rejected["usbl"]["chi2"] == 3
    )  # two before consensus, the outlier


def test_fixes_in_the_dock_without_dvl_keep_the_filter_consistent():
    """A vehicle at rest with no DVL (in the dock, inside the DVL's blanking distance), a 1°
    level prior and 1 cm fixes 1 s late: the shift p(t) − p(t − k) is the filter's own dead
    reckoning, as uncertain as its velocity and tilt, and the fix's H says so
    (updates.usbl_jacobian). Taking the shifted fix as a measurement of p(t) alone, as Solution E
    does, made this filter 10× overconfident (NEES 45 against [2.0, 4.2], 132 of 200 fixes
    rejected, 20 m off); it must stay consistent on average and keep taking the fixes."""
    from test_estimation_consistency import bounds

    p0 = np.diag([0.05**2] * 3 + [np.deg2rad(1.0) ** 2] * 3 + [0.01**2] * 3)  # a docked start
    still = NavScenario(
        duration=12.0,
        trajectory=hover_near_dock(speed_scale=0.0),
        dvl_every=10**9,  # no DVL sample at all
        usbl_sigma=0.01,
        usbl_delay=(1.0, 1.0),
        camera_range=0.0,
    )
    cfg = LocalizationConfig(aiding="usbl")
    runs, nees, fixes, rejected = 20, [], 0, 0
    for seed in range(runs):
        r = run_service(generate(500 + seed, still), cfg, p0, seed=seed, epoch=0.5)
        nees.append(
            [e @ np.linalg.solve(p, e) for e, p in zip(r.error[:, :3], r.covariance[:, :3, :3])]
        )
        usbl = [ev for ev in r.events if ev.sensor == "usbl"]
        fixes, rejected = fixes + len(usbl), rejected + sum(not ev.accepted for ev in usbl)
    lo, hi = bounds(3, runs)
    assert lo <= np.mean(nees) <= hi
    assert rejected <= 0.05 * fixes
