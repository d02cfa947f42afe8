"""Regression tests for the localization divergences of issue 18 (docs/localization.md,
"Robustness").

* the order in which a frame lists its tags must not change the posterior (OpenCV lists them in
  contour order, which changes from frame to frame);
* re-anchoring resets only what PnP pins down and keeps the levelled roll and pitch;
* a 120 hPa/h atmospheric ramp stays inside the filter's model (NEES in bounds);
* a filter whose velocity went wrong is corrected by a coherent DVL stream, not locked out.
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from icedock import config
from icedock.contracts import CameraSample, TagPrior, euler_to_matrix
from icedock.estimation import so3
from icedock.estimation.config import DvlConfig, ImuConfig, LocalizationConfig, PressureConfig
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import BP, E_CW, NAV_DIM, NavState, ProcessNoise
from icedock.estimation.service import LocalizationService
from icedock.estimation.ukf import ManifoldUKF
from synthetic_nav import NavScenario, generate, nav_error, run_service, with_dvl_outliers
from test_estimation_consistency import bounds

P0 = np.diag([0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3)
# A FOG-grade unit, whose small process noise leaves the velocity's uncertainty to grow mostly
# from the tilt (the estimator's model of the simulated KVH 1750, docs/localization_eval.md)
KVH1750 = config.load(
    LocalizationConfig, Path(__file__).parents[1] / "docs/localization_eval/kvh1750_imu.yaml"
).imu
ORDER_RUN = generate(31, NavScenario(duration=4.0))


def _permuted(samples, rng: np.random.Generator, keep: int | None = None):
    """Each camera frame's tags in a random order (and only the first ``keep`` tags of the truth
    order, if given)."""
    out = []
    for s in samples:
        if isinstance(s, CameraSample) and s.tags:
            tags = s.tags[:keep] if keep else s.tags
            s = replace(s, tags=tuple(tags[i] for i in rng.permutation(len(tags))))
        out.append(s)
    return out


def _posterior_by_tag(svc: LocalizationService):
    """Mean and covariance with the marker blocks in tag-id order (slots follow first sight)."""
    f = svc.filter
    order = np.argsort(f.marker_ids)
    idx = np.concatenate([np.arange(NAV_DIM)] + [NAV_DIM + 6 * s + np.arange(6) for s in order])
    return f.x.e[0], f.x.c[0], f.p[np.ix_(idx, idx)], sorted(f.marker_ids)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), keep=st.sampled_from([None, 2]))
def test_posterior_does_not_depend_on_the_order_tags_come_in(seed, keep):
    """Every frame sees all markers in the state (keep=None) or a subset of a growing state
    (keep=2)."""
    cfg = LocalizationConfig(aiding="markers")
    ref = run_service(
        ORDER_RUN,
        cfg,
        P0,
        seed=0,
        samples=_permuted(ORDER_RUN.samples, np.random.default_rng(0), keep),
    )
    shuffled = run_service(
        ORDER_RUN,
        cfg,
        P0,
        seed=0,
        samples=_permuted(ORDER_RUN.samples, np.random.default_rng(seed), keep),
    )
    e0, c0, p0, ids0 = _posterior_by_tag(ref.service)
    e1, c1, p1, ids1 = _posterior_by_tag(shuffled.service)
    assert ids0 == ids1
    assert np.array_equal(e0, e1) and np.array_equal(c0, c1) and np.array_equal(p0, p1)
    assert (
        ref.service.health().covariance_repairs == 0
        and shuffled.service.health().covariance_repairs == 0
    )


@pytest.mark.parametrize("order", [(2, 0, 1), (1, 2), (0, 2, 1), (2,)])
def test_an_update_on_markers_listed_out_of_state_order_is_the_same_update(order):
    """NavFilter.correct with the active markers in any order: the same posterior (linear h, so the
    unscented transform is exact whatever square root the order gives), all markers in view or
    not."""
    rng = np.random.default_rng(4)
    x = NavState.single(so3.exp(rng.normal(0, 0.1, (1, 3)))[0], rng.normal(size=3))
    a = rng.normal(size=(NAV_DIM + 18, NAV_DIM + 18))
    p = a @ a.T * 1e-2 + np.eye(NAV_DIM + 18) * 1e-3  # correlated vehicle and markers
    filters = []
    for slots in (sorted(order), list(order)):
        f = NavFilter(
            ManifoldUKF(),
            ProcessNoise(ImuConfig(), PressureConfig()),
            0.0,
            x,
            p[:NAV_DIM, :NAV_DIM],
            schmidt_markers=True,
        )
        for k in range(3):
            f.augment(TagPrior(k, 0.2, np.array([5.0, k - 1.0, 2.0]), np.eye(3), 0.02, 0.01))
        f.p = p.copy()
        z = np.concatenate([np.array([5.0, s - 1.0, 2.0]) - x.p[0] + 0.01 * (s + 1) for s in slots])

        def h(xs):
            return (xs.mp - xs.p[:, None, :]).reshape(len(xs.e), -1)

        innov, active = f.innovation(h, z, np.eye(len(z)) * 1e-4, slots)
        f.correct(innov, active)
        filters.append(f)
    ref, permuted = filters
    assert np.allclose(ref.x.e, permuted.x.e, atol=1e-12) and np.allclose(
        ref.p, permuted.p, atol=1e-12
    )
    assert np.all(np.linalg.eigvalsh(permuted.p) > 0.0) and permuted.ukf.repairs == 0


def test_reanchoring_keeps_the_levelled_attitude_and_releases_a_wrong_pressure_offset():
    """A 2 m, 20° jump and a 0.5 m depth error hidden in the pressure offset, undone from the
    tags.  The current, learnt (as the velocity) through body-frame measurements, turns with
    the heading."""
    run = generate(7, NavScenario(duration=10.0))
    before = {}

    def jump(svc, t):
        if t == pytest.approx(5.0):
            f = svc.filter
            e = f.x.e.copy()
            e[0, :3] += np.array([1.5, -1.2, 0.5])
            e[0, 12] -= (
                1000.0 * 9.81 * 0.5
            )  # the offset that keeps the pressure prediction: a confident, wrong depth
            e[0, E_CW] = CURRENT  # no water track here: nothing else moves it
            f.x = f.x.replace(e=e, c=so3.exp(np.array([0.0, 0.0, np.deg2rad(20.0)])) @ f.x.c)
            before.update(
                level=so3.log(run.c_b_n[run.index(t)] @ f.x.c[0].T)[:2],
                p_level=f.p[3:5, 3:5].copy(),
            )

    result = run_service(
        run, LocalizationConfig(aiding="markers"), P0, seed=7, hook=jump, epoch=0.1
    )
    svc = result.service
    (event,) = svc.reanchorings
    assert event.pressure_offset_released and event.depth_shift_m == pytest.approx(-0.5, abs=0.1)
    # towards the truth, as far as the ring tells heading: at 4.5 m a heading error and a
    # lateral offset look alike (over the seeds 3–11 the shift ranges from −3° to −32°), and the
    # filter then settles it (below)
    assert abs(20.0 + event.heading_shift_deg) < 20.0
    k = int(np.searchsorted(result.t, event.t))
    # roll and pitch error unchanged by the re-anchoring (free PnP's is 17° off here)
    assert np.allclose(result.error[k, 3:5], before["level"], atol=np.deg2rad(0.05))
    after = result.t >= event.t + 1.0
    assert np.all(np.abs(result.error[after, 2]) < 0.05)  # depth: the tilt is known
    assert np.all(
        np.linalg.norm(result.error[after, :3], axis=1) < 0.5
    )  # the ring is weak in lateral/yaw
    assert np.all(np.abs(result.error[after, 5]) < np.deg2rad(5.0))
    offset_error = run.pressure_offset[run.index(svc.filter.t)] - svc.filter.x.e[0, 12]
    assert abs(offset_error) < 3.0 * np.sqrt(svc.filter.p[BP, BP])
    turn = euler_to_matrix(0.0, 0.0, np.deg2rad(event.heading_shift_deg))[:2, :2]
    np.testing.assert_allclose(svc.filter.x.e[0, E_CW], turn @ CURRENT, atol=1e-12)


CURRENT = np.array([0.05, 0.0])  # m/s


@pytest.mark.slow  # 70 s
def test_a_120_hPa_per_hour_ramp_stays_consistent():
    """Atmospheric pressure rising at 120 hPa/h (3.33 Pa/s) for 60 s near the tags: NEES inside
    its 95 % bound."""
    runs, rate = 6, 12000.0 / 3600.0
    nees = []
    for seed in range(runs):
        run = generate(500 + seed, NavScenario(duration=60.0))
        ramp = rate * run.t
        samples = [
            replace(s, pressure=s.pressure + rate * s.t_valid) if hasattr(s, "pressure") else s
            for s in run.samples
        ]
        result = run_service(run, LocalizationConfig(), P0, seed=seed, samples=samples)
        nees.append(result.nees)
        k = run.index(result.service.filter.t)
        f = result.service.filter
        assert abs(run.pressure_offset[k] + ramp[k] - f.x.e[0, 12]) < 3.0 * np.sqrt(f.p[BP, BP])
    lo, hi = bounds(9, runs)
    mean = np.mean(nees, axis=0)
    assert lo <= mean.mean() <= hi, (mean.mean(), lo, hi)
    assert np.mean((mean >= lo) & (mean <= hi)) >= 0.9


@pytest.mark.parametrize("error", [0.3, -0.3], ids=["too_fast", "too_slow"])
@pytest.mark.parametrize("imu", [ImuConfig(), KVH1750], ids=["mems", "kvh1750"])
def test_a_filter_with_a_wrong_velocity_is_corrected_by_the_dvl_not_tilted(error, imu):
    """0.3 m/s of velocity error the filter is sure it does not have (σ 5 mm/s).

    χ² rejects the samples until the filter's covariance has grown into the error, and the
    first sample through the gate continues the rejected ones: the filter must take it as the
    velocity error it is.  Its velocity covariance grew mostly through its tilt (g·δθ), and
    fused as it comes the sample explains the 0.3 m/s as a 2° tilt, which then drives the
    velocity off again (13 rejections and an error back at 0.055 m/s with the KVH model, before
    the consensus released the velocity for a sample that continues a rejected stream).
    """
    run = generate(9, NavScenario(duration=12.0, imu=imu))
    cfg = LocalizationConfig(aiding="dead_reckoning", imu=imu)
    svc = LocalizationService(cfg, run.tag_priors, run.scenario.camera)
    p0 = P0.copy()
    p0[6:9, 6:9] = np.eye(3) * 0.005**2
    svc.initialize(
        0.0, run.position[0], run.c_b_n[0], p0, run.velocity[0] + np.array([error, 0.0, 0.0])
    )
    events = []
    svc.listeners.append(events.append)
    for s in run.samples:
        svc.push(s)
    svc.advance(2.0)
    f = svc.filter
    e = nav_error(run, run.index(f.t), f)
    assert np.linalg.norm(e[6:9]) < 0.03  # corrected within 2 s (10 DVL samples)
    assert np.all(np.abs(e[3:5]) < 3.0 * np.sqrt(p0[3, 3]))  # and not blamed on the tilt
    released = [ev for ev in events if ev.sensor == "dvl" and ev.reason == "consensus"]
    assert released and released[0].accepted
    svc.advance(run.t[-1])
    h = svc.health()
    assert h.rejected.get("dvl", {}).get("chi2", 0) < cfg.dvl.consensus_count
    f = svc.filter
    assert np.linalg.norm(nav_error(run, run.index(f.t), f)[6:9]) < 0.03


def test_dvl_outlier_bursts_get_no_consensus():
    """Random 1–3 m/s outliers in a burst do not agree with each other: all rejected, none fused."""
    run = generate(12, NavScenario(duration=20.0))
    samples, n_out = with_dvl_outliers(
        run, lambda s: 8.0 <= s.t_valid < 10.0, seed=1
    )  # ten in a row
    cfg = LocalizationConfig(aiding="dead_reckoning")
    clean = run_service(run, cfg, P0, seed=1, epoch=0.2)
    dirty = run_service(run, cfg, P0, seed=1, epoch=0.2, samples=samples)
    assert sum(dirty.service.health().rejected["dvl"].values()) == n_out
    assert np.max(np.linalg.norm(dirty.error[:, :3] - clean.error[:, :3], axis=1)) < 0.05


def test_the_paper_replica_jump_rule_rejects_only_jumps_above_3_mps():
    """The paper's rule (DvlConfig.jump_mps, the paper-replica configuration): 4–6 m/s jumps
    are rejected and leave the estimate as it was; 0.5 m/s outliers pass it and are fused,
    where icedock's checks reject them: that is the difference the campaigns measure."""
    run = generate(12, NavScenario(duration=20.0))
    hit = lambda s: 8.0 <= s.t_valid < 10.0  # noqa: E731  # ten samples in a row
    replica = LocalizationConfig(aiding="dead_reckoning", dvl=DvlConfig(jump_mps=3.0))
    clean = run_service(run, replica, P0, seed=1, epoch=0.2)
    jumps, n_jumps = with_dvl_outliers(run, hit, seed=1, magnitude=(4.0, 6.0))
    jumped = run_service(run, replica, P0, seed=1, epoch=0.2, samples=jumps)
    rejected = jumped.service.health().rejected["dvl"]
    assert rejected == {"jump": n_jumps}
    assert np.max(np.linalg.norm(jumped.error[:, :3] - clean.error[:, :3], axis=1)) < 0.05
    small, n_small = with_dvl_outliers(run, hit, seed=1, magnitude=(0.5, 0.5))
    fused = run_service(run, replica, P0, seed=1, epoch=0.2, samples=small)
    assert sum(fused.service.health().rejected.get("dvl", {}).values()) == 0
    ours = run_service(
        run, LocalizationConfig(aiding="dead_reckoning"), P0, seed=1, epoch=0.2, samples=small
    )
    assert sum(ours.service.health().rejected["dvl"].values()) == n_small
    moved = lambda r: np.max(np.linalg.norm(r.error[:, :3] - clean.error[:, :3], axis=1))  # noqa: E731
    # ten 0.5 m/s samples over 2 s, fused at the DVL's σ: a tenth of a metre and more
    assert moved(ours) < 0.05 and moved(fused) > 0.1


def test_a_tag_with_a_clipped_corner_is_dropped_not_the_frame():
    """A rod over one tag's corner pulls it 4 px (a partial decode, docs/sensors.md): that tag is
    rejected as an outlier, the frame's other tags are fused, nothing is re-anchored."""
    run = generate(13, NavScenario(duration=8.0))
    cam = run.scenario.camera
    samples, clipped = [], 0
    for s in run.samples:
        if isinstance(s, CameraSample) and 4.0 <= s.t_valid < 6.0 and len(s.tags) >= 3:
            o = s.tags[0]
            px = o.pixels.copy()
            px[0] += [4.0, -2.0]
            s = replace(s, tags=(replace(o, pixels=px, bearings=cam.bearings(px)),) + s.tags[1:])
            clipped += 1
        samples.append(s)
    result = run_service(run, LocalizationConfig(aiding="markers"), P0, seed=13, samples=samples)
    h = result.service.health()
    assert clipped >= 15
    assert h.rejected["camera"] == {"tag_outlier": clipped}
    assert h.reinitializations == 0
    frames = [e for e in result.events if e.sensor == "camera"]
    assert len(frames) >= 60 and all(e.accepted and e.reason == "ok" for e in frames)


# the noise figures and initial 1σ whose bounds keep the filter's numbers representable
NOISE_FIELDS = {
    "imu": ("gyro_noise_density", "accel_noise_density", "gyro_bias_walk", "accel_bias_walk",
            "gyro_bias_sigma", "accel_bias_sigma"),
    "dvl": ("scale_sigma",),
    "water_track": ("current_sigma", "current_walk"),
    "pressure": ("sigma", "offset_sigma", "offset_walk", "offset_rate_sigma", "offset_rate_walk"),
    "zero_velocity": ("sigma",),
    "markers": ("reinit_sigma_position", "reinit_sigma_yaw"),
}  # fmt: skip


@pytest.mark.parametrize("bound", ["min", "max"])
def test_every_noise_figure_at_its_bound_keeps_the_filter_finite(bound):
    """An audit: pressure σ 0 (then the least allowed) and densities of 1e100 diverged to 1e18 m
    with hundreds of covariance repairs, 1e300 overflowed; the bounds are where it still holds."""
    cfg = LocalizationConfig(aiding="full")
    for section, names in NOISE_FIELDS.items():
        part = getattr(cfg, section)
        meta = {f.name: f.metadata for f in dataclasses.fields(part)}
        cfg = replace(cfg, **{section: replace(part, **{n: meta[n][bound] for n in names})})
    result = run_service(generate(7, NavScenario(duration=10.0)), cfg, P0)
    assert np.isfinite(result.error).all() and np.isfinite(result.covariance).all()
    assert result.service.health().covariance_repairs == 0
    assert np.abs(result.error[:, :3]).max() < 1.0  # 10 s, with tags, DVL and USBL in view


def test_a_noise_figure_beyond_its_bound_is_refused_at_its_line():
    with pytest.raises(config.InputError) as exc:
        config.load_text(LocalizationConfig, "imu:\n  accel_noise_density: 1.0e+300\n", "c.yaml")
    assert str(exc.value).startswith("c.yaml:2:")
    assert "accel_noise_density: value 1e+300 m/s²/√Hz out of range [1e-07, 1.0]" in str(exc.value)
