"""The DVL's water track: the current as a state, and dead reckoning through a loss of bottom lock.

A vehicle hovers in a current; its DVL gives bottom track and water track for the first
minute, then loses the bottom for two minutes (deep water) while the water track goes on.
"""

from __future__ import annotations

import numpy as np
import pytest
from icedock.contracts import DvlSample
from icedock.estimation.config import LocalizationConfig, WaterTrackConfig
from icedock.estimation.ins import CW, E_CW
from synthetic_nav import NavScenario, generate, run_service

P0 = np.diag([0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3)
CURRENT = np.array([0.06, -0.03])  # m/s, north and east
LOSS = (60.0, 180.0)  # s without bottom lock


def _fly(water_track: bool, seed: int = 4):
    run = generate(seed, NavScenario(duration=200.0, water_current=tuple(CURRENT)))
    samples = [
        s for s in run.samples if not (isinstance(s, DvlSample) and LOSS[0] <= s.t_valid < LOSS[1])
    ]
    cfg = LocalizationConfig(
        aiding="dead_reckoning", water_track=WaterTrackConfig(enabled=water_track)
    )
    currents = {}

    def note_current(svc, t):
        f = svc.filter
        currents[round(t)] = (f.x.e[0, E_CW].copy(), np.sqrt(np.diag(f.p[CW, CW])))

    flight = run_service(run, cfg, P0, seed=1, epoch=1.0, samples=samples, hook=note_current)
    return flight, currents


@pytest.fixture(scope="module")
def flights():
    return {on: _fly(on) for on in (True, False)}


def test_the_current_is_learnt_while_both_tracks_run(flights):
    """Bottom track minus water track is the current: after a minute of both, the estimate is
    within 3σ of the truth, and σ is the steady state of a walk q seen through the two tracks'
    difference (σ_d = √(1² + 2²) cm/s per axis, every T = 0.2 s): σ ≈ √(q σ_d √T) = 3.1 mm/s,
    far inside the 0.1 m/s prior."""
    _, currents = flights[True]
    estimate, sigma = currents[int(LOSS[0])]
    q, sigma_d = WaterTrackConfig().current_walk, np.hypot(0.01, 0.02)
    np.testing.assert_allclose(sigma, np.sqrt(q * sigma_d * np.sqrt(0.2)), rtol=0.3)
    assert np.all(np.abs(estimate - CURRENT) < 3.0 * sigma)


def test_water_track_carries_the_position_through_a_loss_of_bottom_lock(flights):
    """Two minutes without bottom lock.  On the IMU alone (no water track) the velocity is
    unaided and the position runs away by tens of metres; with the water track the velocity
    is held to the current's error, and the position error at the end stays within the
    filter's own 3σ and under a metre (σ grows as the current's walk says:
    √(σ_p² + (σ_w T)² + q² T³ / 3) ≈ 0.85 m per axis after T = 120 s)."""
    with_water, _ = flights[True]
    without, _ = flights[False]
    k = int(np.searchsorted(with_water.t, LOSS[1] - 1e-6))
    err = np.linalg.norm(with_water.error[k, :2])
    sigma = np.sqrt(np.diag(with_water.covariance[k])[:2])
    assert err < 1.0
    assert np.all(np.abs(with_water.error[k, :2]) < 3.0 * sigma)
    drift = np.linalg.norm(without.error[k, :2])
    assert drift > 20.0 * err, (drift, err)
    accepted = with_water.service.health().accepted["water_track"]
    assert accepted > 0.99 * 5 * 200  # every ping at 5 Hz but the gate's 1e-4 share
