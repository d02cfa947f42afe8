"""IMU: noise statistics against the configured datasheet values (Allan deviation), and the
truth it samples (body rate, specific force with gravity and lever arm).

Tolerances.  An Allan deviation estimated from n samples at cluster size m has, per axis,
at least K = n/m − 1 nearly independent squared differences (the overlapping estimator only
does better), so its relative standard error is about 1/√(2K); pooled over three axes
1/√(6K).  Each test is sized so that 10 % (the acceptance bound) is ≥ 4 such errors, and checks
that sizing before checking the value.
"""

import numpy as np
import pytest
from icedock.contracts import GRAVITY
from icedock.sim.imu import IMU_PRESETS, TriadNoiseGenerator, allan_deviation
from icedock.sim.sensing import read_truth
from icedock.streams import stream
from sensor_world import tank

TRIADS = [(preset, triad) for preset in IMU_PRESETS for triad in ("gyro", "accel")]


def relative_error_bound(n: int, m: int) -> float:
    """Four standard errors of a three-axis pooled Allan deviation."""
    return 4.0 / np.sqrt(6.0 * (n // m - 1))


def pooled_adev(noise, rate_hz: float, n: int, tau: float, seed: int = 0) -> float:
    gen = TriadNoiseGenerator(noise, rate_hz, np.random.default_rng(seed))
    x = gen.draw(n)
    return float(np.sqrt(np.mean(allan_deviation(x, rate_hz, [tau])[0] ** 2)))


@pytest.mark.parametrize("preset,triad", TRIADS)
def test_white_noise_density_from_allan_deviation_at_1s(preset, triad):
    """σ(τ = 1 s) = N (plus the bias walk's K²/3, < 0.3 % here) at the IMU's 100 Hz."""
    noise = getattr(IMU_PRESETS[preset], triad)
    n, rate = 120_000, 100.0  # 20 minutes
    bound = relative_error_bound(n, int(rate))
    assert bound <= 0.10
    measured = pooled_adev(noise, rate, n, 1.0, seed=TRIADS.index((preset, triad)))
    assert measured == pytest.approx(float(noise.allan_deviation(1.0)), rel=bound)
    assert measured == pytest.approx(noise.noise_density, rel=0.10)


def bias_walk_estimate(
    noise, rate_hz: float, clusters: int, multiple: float = 10.0, seed: int = 0
) -> tuple[float, float]:
    """K from the Allan variance at τ = multiple × τ* (where the walk is ``multiple`` × the white
    part), and its 4σ bound."""
    tau_star = np.sqrt(3.0) * noise.noise_density / noise.bias_walk
    tau = multiple * tau_star
    m = int(round(tau * rate_hz))
    tau = m / rate_hz
    n = (clusters + 1) * m
    avar = pooled_adev(noise, rate_hz, n, tau, seed) ** 2
    k = np.sqrt(3.0 * (avar - noise.noise_density**2 / tau) / tau)
    # the white part is 1/(multiple + 1) of the variance: it scales K's relative error up
    return float(k), (1.0 + 1.0 / multiple) * relative_error_bound(n, m)


@pytest.mark.parametrize("preset,triad", TRIADS)
def test_bias_random_walk_from_allan_slope(preset, triad):
    """K from the +½ slope of the Allan curve.  The generator is the sensor's own, at a rate
    giving 20 samples a cluster (the model is rate-independent; the next test uses 100 Hz)."""
    noise = getattr(IMU_PRESETS[preset], triad)
    tau = 10.0 * np.sqrt(3.0) * noise.noise_density / noise.bias_walk
    k, bound = bias_walk_estimate(
        noise, 20.0 / tau, clusters=800, seed=TRIADS.index((preset, triad))
    )
    assert bound <= 0.10
    assert k == pytest.approx(noise.bias_walk, rel=bound)


def test_bias_random_walk_at_100hz_mti_gyro():
    """The same at the IMU's own 100 Hz: 2.5 M samples (7 h) of the MTi's gyros."""
    noise = IMU_PRESETS["mti"].gyro
    k, bound = bias_walk_estimate(noise, 100.0, clusters=400, multiple=5.0)
    assert bound <= 0.10
    assert k == pytest.approx(noise.bias_walk, rel=bound)


def test_allan_minimum_is_the_datasheet_bias_instability():
    for model in IMU_PRESETS.values():
        for noise in (model.gyro, model.accel):
            taus = np.geomspace(0.01, 1e6, 4000)
            assert noise.allan_deviation(taus).min() == pytest.approx(
                noise.bias_instability, rel=1e-4
            )


def test_turn_on_bias_spread():
    noise = IMU_PRESETS["kvh1750"].gyro
    biases = np.array(
        [TriadNoiseGenerator(noise, 100.0, stream(s, "imu")).bias for s in range(2000)]
    )
    # std of a std from 6000 normals: 0.9 %; 4σ
    assert biases.std() == pytest.approx(noise.turn_on_bias, rel=0.04)


def test_truth_specific_force_matches_finite_differences_with_lever_arm():
    """f_b = C_n^b (a_n − g_n) at a lever arm, against central differences of MuJoCo's motion."""
    sim = tank()
    sim.command(np.array([0.8, -0.2, 0.5, -0.4, 0.6, 0.1]))  # surge, yaw, heave and pitch at once
    r = np.array([0.3, -0.1, 0.2])
    sim.step(500)
    samples = []
    for _ in range(3):
        samples.append(read_truth(sim))
        sim.step()
    before, now, after = samples
    v_point_n = [s.c_b_n @ s.point_velocity_b(r) for s in (before, after)]
    a_n = (v_point_n[1] - v_point_n[0]) / (after.t - before.t)
    expected = now.c_b_n.T @ (a_n - np.array([0.0, 0.0, GRAVITY]))
    assert (
        np.linalg.norm(now.omega_b) > 0.05 and np.linalg.norm(now.accel_n) > 0.02
    )  # a real test of the terms
    np.testing.assert_allclose(now.specific_force_b(r), expected, atol=2e-3)
