"""USBL: the message chain's timing (against an independent root-finding of the same chain) and
the fix statistics.  The vehicle is a scripted track, so positions are known at every instant."""

import numpy as np
import pytest
from icedock.sim import frames
from icedock.sim.faults import FaultSchedule
from icedock.sim.usbl import Usbl, UsblBase, UsblConfig
from scipy.optimize import brentq
from sensor_world import noise_free

BODY = 1


class Track:
    """Stands in for MjData: the modem moves as p0 + v t."""

    def __init__(self, p0, v):
        self.p0, self.v = np.asarray(p0, float), np.asarray(v, float)
        self.xpos = np.zeros((2, 3))
        self.xmat = np.tile(np.eye(3).ravel(), (2, 1))
        self.at(0.0)

    def position(self, t):
        return self.p0 + self.v * t

    def at(self, t):
        self.time = t
        self.xpos[BODY] = frames.ned_to_mj(self.position(t))
        return self


def run(
    track,
    seconds,
    config=UsblConfig(),
    dt=0.002,
    seed=0,
    faults=FaultSchedule(),
    base=(0.0, 0.0, 0.0),
):
    usbl = Usbl(config, UsblBase.at(base), BODY, np.random.default_rng(seed), faults)
    out = []
    for k in range(int(round(seconds / dt)) + 1):
        out += usbl.advance(track.at(k * dt))
    return usbl, out


def expected_chain(track, t_ping, config, base):
    """(t_valid, t_arrival) of a fix pinged at t_ping, by solving each wavefront equation."""
    c, b = config.sound_speed_mps, np.asarray(base, float)

    def heard(t_emit):
        return brentq(
            lambda t: c * (t - t_emit) - np.linalg.norm(track.position(t) - b),
            t_emit,
            t_emit + 10.0,
            xtol=1e-12,
        )

    t_reply = heard(t_ping) + config.turnaround_s
    t_base = t_reply + np.linalg.norm(track.position(t_reply) - b) / c
    t_end = t_base + config.fix_time_s + config.message_duration
    return t_reply, heard(t_end) + config.processing_latency_s


@pytest.mark.parametrize(
    "start,velocity", [((15.0, 3.0, 2.0), (0.0, 0.0, 0.0)), ((800.0, 0.0, 10.0), (0.7, 0.7, 0.0))]
)
def test_delay_is_the_message_chain_and_validity_is_the_reply(start, velocity):
    config = UsblConfig(dropout_probability=0.0)
    track = Track(start, velocity)
    usbl, fixes = run(track, 12.0, config)
    assert len(fixes) >= 5
    for fix in fixes:
        # which ping: the schedule's slot whose chain gives this validity time
        chains = [expected_chain(track, float(k), config, (0, 0, 0)) for k in range(13)]
        t_valid, t_arrival = min(chains, key=lambda ch: abs(ch[0] - fix.t_valid))
        assert fix.t_valid == pytest.approx(t_valid, abs=1e-3)
        assert fix.t_arrival == pytest.approx(t_arrival, abs=1e-3)
    delay = fixes[0].t_arrival - fixes[0].t_valid
    if np.linalg.norm(start) < 100:
        assert 0.9 < delay < 1.1  # "of order a second even in the basin"
    else:
        assert delay > 2.0
        assert usbl.counters.dropped["base_busy"] > 0  # a 2-s cycle cannot keep a 1-Hz schedule


@pytest.mark.parametrize("slant_range", [10.0, 400.0])
def test_fix_errors_follow_the_reported_covariance(slant_range):
    """Normalised errors eᵀ Σ⁻¹ e of a correct model are χ²(2): mean 2, std 2/√n of the mean."""
    config = UsblConfig(dropout_probability=0.0)
    track = Track((slant_range * 0.6, slant_range * 0.8, 0.0), (0.0, 0.0, 0.0))
    _, fixes = run(track, 400.0, config, dt=0.01, base=(0.0, 0.0, 0.0))
    n = len(fixes)
    assert n >= 150
    nis = []
    for f in fixes:
        e = f.position - track.position(f.t_valid)[:2]
        nis.append(e @ np.linalg.solve(f.covariance, e))
    assert np.mean(nis) == pytest.approx(2.0, abs=4 * 2.0 / np.sqrt(n))
    cross_range_sigma = np.sqrt(np.linalg.eigvalsh(fixes[0].covariance).max())
    assert cross_range_sigma == pytest.approx(
        slant_range * np.deg2rad(config.bearing_sigma_deg), rel=0.05
    )


def test_dropouts_at_the_configured_rate():
    config = UsblConfig(dropout_probability=0.2)
    usbl, fixes = run(Track((10.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 500.0, config, dt=0.02)
    dropped = usbl.counters.dropped["dropout"]
    pings = dropped + len(fixes)
    assert pings >= 480
    # binomial: 4σ = 4 √(p(1−p)/n)
    assert dropped / pings == pytest.approx(0.2, abs=4 * np.sqrt(0.16 / pings))


def test_a_surveyed_transceiver_pose_off_the_true_one_biases_the_fixes_by_its_geometry():
    """The base turns range and direction into a fix with its survey: a 0.5° yaw and 5 cm
    position error move a fix at 300 m by the survey's offset plus 300 m × 0.5° across the
    line of sight (2.6 m), which the covariance does not know of."""
    yaw = np.deg2rad(0.5)
    c = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0, 0, 1]])
    survey = (np.array([0.05, -0.03, 0.0]), c)
    config = noise_free(
        UsblConfig,
        dropout_probability=0.0,
        range_sigma_m=0.0,
        range_sigma_fraction=0.0,
        bearing_sigma_deg=0.0,
    )
    track = Track((180.0, 240.0, 0.0), (0.0, 0.0, 0.0))
    usbl = Usbl(
        config,
        UsblBase(np.zeros(3), surveyed=survey),
        BODY,
        np.random.default_rng(0),
        FaultSchedule(),
    )
    fixes = []
    for k in range(int(round(10.0 / 0.01)) + 1):
        fixes += usbl.advance(track.at(k * 0.01))
    assert fixes
    expected = (survey[0] + c @ track.position(0.0))[:2]
    for f in fixes:
        np.testing.assert_allclose(f.position, expected, atol=1e-6)
    across = np.linalg.norm(fixes[0].position - survey[0][:2] - track.position(0.0)[:2])
    assert across == pytest.approx(300.0 * yaw, rel=1e-3)
