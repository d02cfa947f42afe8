"""DVL: beams ray-cast against the tank, noise as configured, bottom lock, walls."""

import mujoco
import numpy as np
import pytest
from icedock.contracts import euler_to_matrix
from icedock.sim import frames
from icedock.sim.dvl import Dvl, DvlConfig
from icedock.sim.faults import FaultSchedule
from icedock.sim.sensing import read_truth
from sensor_world import noise_free, tank

FLOOR = 8.0


def place(sim, position_ned, c_b_n=np.eye(3), velocity_b=(0.0, 0.0, 0.0)):
    """Put the vehicle at a pose with a body velocity (no stepping) and update the kinematics."""
    h = sim.hydro
    sim.data.qpos[h.qpos : h.qpos + 3] = frames.ned_to_mj(position_ned)
    sim.data.qpos[h.qpos + 3 : h.qpos + 7] = frames.quat_mj_from_c_b_n(c_b_n)
    sim.data.qvel[h.dof : h.dof + 3] = frames.ned_to_mj(c_b_n @ np.asarray(velocity_b, float))
    sim.data.qvel[h.dof + 3 : h.dof + 6] = 0.0
    mujoco.mj_forward(sim.model, sim.data)


def make(config=DvlConfig(), seed=0, **tank_kw):
    sim = tank(floor_depth=FLOOR, **tank_kw)
    return sim, Dvl(config, sim.model, sim.hydro.body, np.random.default_rng(seed), FaultSchedule())


def test_altitude_from_the_floor_and_velocity_noise_as_configured():
    """Per-axis σ = σ_beam √diag((BᵀB)⁻¹): 0.84 cm/s horizontal, 0.28 cm/s vertical for 4 beams."""
    sim, dvl = make()
    v = np.array([0.4, -0.1, 0.05])
    place(sim, [0.0, 0.0, 3.0], velocity_b=v)
    truth = read_truth(sim)
    samples = [dvl.measure(sim.data, truth) for _ in range(3000)]
    assert all(s.bottom_lock for s in samples)
    assert samples[0].altitude == pytest.approx(FLOOR - 3.0 - DvlConfig().position_b[2], abs=1e-6)
    err = np.array([s.velocity for s in samples]) - dvl.scale * v
    beams = DvlConfig().beams_b
    sigma = DvlConfig().beam_sigma_mps * np.sqrt(np.diag(np.linalg.inv(beams.T @ beams)))
    # std of a std from 3000 samples: 1.3 %; 4σ
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=0.052)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=4 * sigma.max() / np.sqrt(3000))
    assert samples[0].sigma == pytest.approx(sigma.max())
    assert sigma[0] == pytest.approx(0.005 / (np.sqrt(2) * np.sin(np.deg2rad(25))))


def test_bottom_lock_lost_above_max_altitude_and_regained():
    sim, dvl = make(DvlConfig(max_altitude_m=3.0))
    locks = []
    for depth in (2.0, 4.0, 5.5, 2.0):  # altitudes 5.86, 3.86, 2.36, 5.86 m
        place(sim, [0.0, 0.0, depth])
        s = dvl.measure(sim.data, read_truth(sim))
        locks.append(s.bottom_lock)
        if not s.bottom_lock:
            assert np.isnan(s.velocity).all() and np.isnan(s.sigma)
    assert locks == [False, False, True, False]
    # a no-lock ping is delivered (the vehicle refuses it), not dropped
    assert dvl.counters.samples == 4 and not dvl.counters.dropped


def test_three_beams_still_lock_two_do_not():
    """Nose-up pitch and a growing roll tilt the forward-port, then the aft-port beam away from the
    floor until their slant ranges pass the maximum; three beams still give a solution."""
    sim, dvl = make(DvlConfig(max_altitude_m=6.0))
    place(sim, [0.0, 0.0, 3.0])  # altitude 4.86 m: all four beams return
    assert dvl.measure(sim.data, read_truth(sim)).bottom_lock
    ranges = []
    for roll_deg in (0.0, 20.0, 35.0):
        place(sim, [0.0, 0.0, 3.0], euler_to_matrix(np.deg2rad(roll_deg), np.deg2rad(12.0), 0.0))
        ranges.append(dvl.beam_ranges(sim.data, read_truth(sim)))
        sample = dvl.measure(sim.data, read_truth(sim))
        assert sample.bottom_lock == (np.isfinite(ranges[-1]).sum() >= 3)
    assert [int(np.isfinite(r).sum()) for r in ranges] == [4, 3, 2]


def test_beams_on_a_wall_keep_the_velocity_but_shorten_the_altitude():
    """A real DVL tracks whatever surface a beam sees: a wall 1 m ahead takes the forward beams."""
    sim, dvl = make(noise_free(DvlConfig, beam_sigma_mps=0.0, scale_error=0.0), wall_north=1.0)
    v = np.array([0.2, 0.05, 0.0])
    place(sim, [0.0, 0.0, 2.0], velocity_b=v)
    truth = read_truth(sim)
    ranges = dvl.beam_ranges(sim.data, truth)
    beams = DvlConfig().beams_b
    cos25 = np.cos(np.deg2rad(25.0))
    altitude = FLOOR - 2.0 - DvlConfig().position_b[2]
    forward = beams[:, 0] > 0
    np.testing.assert_allclose(
        ranges[forward], 1.0 / beams[forward, 0], rtol=1e-9
    )  # slant range to the wall
    np.testing.assert_allclose(ranges[~forward], altitude / cos25, rtol=1e-9)
    sample = dvl.measure(sim.data, truth)
    assert sample.bottom_lock
    np.testing.assert_allclose(sample.velocity, v, atol=1e-12)
    assert sample.altitude == pytest.approx(np.mean(ranges) * cos25)
    assert sample.altitude < altitude - 1.0


def test_a_misaligned_head_reports_the_velocity_in_its_own_frame():
    """The vehicle is told the nominal alignment; a head turned 0.5° in yaw reports the body
    velocity turned back by it, so dead reckoning on it drifts across track by 0.87 % of the
    distance run."""
    yaw = np.deg2rad(0.5)
    turn = euler_to_matrix(0.0, 0.0, yaw)  # C from the head to b
    config = noise_free(DvlConfig, beam_sigma_mps=0.0, scale_error=0.0)
    sim = tank(floor_depth=FLOOR)
    dvl = Dvl(config, sim.model, sim.hydro.body, np.random.default_rng(0), FaultSchedule(), turn)
    v = np.array([1.0, 0.0, 0.0])
    place(sim, [0.0, 0.0, 3.0], velocity_b=v)
    sample = dvl.measure(sim.data, read_truth(sim))
    assert sample.bottom_lock
    np.testing.assert_allclose(sample.velocity, turn.T @ v, atol=1e-9)
    assert -sample.velocity[1] == pytest.approx(np.sin(yaw), rel=1e-6)  # 8.7 mm/s at 1 m/s


def test_water_track_is_the_velocity_through_the_water_where_the_water_is_clear():
    """Exact without noise: b-frame velocity less the current, C_n^b w.  With the floor inside
    the tracked cell (1.36 m below the head, the cell reaching 3 m) there is no water track, and
    it is counted."""
    config = noise_free(
        DvlConfig,
        beam_sigma_mps=0.0,
        scale_error=0.0,
        water_beam_sigma_mps=0.0,
        water_layer_sigma_mps=0.0,
    )
    sim, dvl = make(config)
    c = euler_to_matrix(0.05, -0.1, 0.7)
    v, current = np.array([0.5, -0.1, 0.02]), np.array([0.08, -0.05, 0.0])
    place(sim, [0.0, 0.0, 3.0], c, velocity_b=v)
    truth = read_truth(sim)
    dvl.measure(sim.data, truth)
    sample = dvl.water_track(truth, current)
    np.testing.assert_allclose(sample.velocity, v - c.T @ current, atol=1e-12)
    np.testing.assert_allclose(dvl.measure(sim.data, truth).velocity, v, atol=1e-12)
    place(sim, [0.0, 0.0, 6.5], c, velocity_b=v)
    truth = read_truth(sim)
    dvl.measure(sim.data, truth)
    assert dvl.water_track(truth, current) is None
    assert dvl.stream_counters["water_track"].dropped["no_water_layer"] == 1


def test_the_water_layer_wanders_as_a_first_order_process():
    """The tracked water's own motion: 1σ and time constant as configured (here 5 mm/s and
    1 s, so that 20 000 pings hold 4 000 time constants: about 4 000 independent draws, which
    give σ to ±1.1 % and ρ(1 s) = e⁻¹ to ±0.014 (1σ); the bounds are ~4σ)."""
    config = noise_free(
        DvlConfig, beam_sigma_mps=0.0, water_beam_sigma_mps=0.0, water_layer_tau_s=1.0
    )
    sim, dvl = make(config)
    place(sim, [0.0, 0.0, 3.0])
    truth = read_truth(sim)
    dvl.measure(sim.data, truth)
    wander = -np.array([dvl.water_track(truth, np.zeros(3)).velocity[:2] for _ in range(20000)])
    wander /= dvl.scale
    np.testing.assert_allclose(wander.std(axis=0), 0.005, rtol=0.045)
    lag = int(config.rate_hz * config.water_layer_tau_s)
    rho = [np.corrcoef(w[:-lag], w[lag:])[0, 1] for w in wander.T]
    np.testing.assert_allclose(rho, np.exp(-1.0), atol=0.05)
