"""Samples with no place in time: a non-finite time of arrival or validity, or a time of
validity after the arrival, are refused when pushed, counted and logged; a sample pushed before
it arrives waits for its arrival (the audit found the first crashing ``advance`` and the second
never fused nor counted)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from icedock.contracts import (
    CameraModel,
    CameraSample,
    DvlSample,
    PressureSample,
    Sample,
    UsblSample,
)
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.service import LocalizationService
from synthetic_nav import NavScenario, generate, run_service

P0 = np.diag([0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3)
NAN = float("nan")


def test_samples_with_no_place_in_time_are_refused_and_change_nothing():
    run = generate(5, NavScenario(duration=20.0))
    pressure, dvl = run.of_type(PressureSample), run.of_type(DvlSample)
    bad = [
        replace(pressure[100], t_arrival=NAN),  # made the next advance() raise
        replace(pressure[110], t_valid=NAN),
        replace(pressure[120], t_arrival=np.inf, t_valid=-np.inf),
        # valid 100 s ahead of the filter, but arrived now: it would have waited, uncounted
        replace(pressure[130], t_valid=pressure[130].t_arrival + 100.0),
        replace(dvl[40], t_valid=dvl[40].t_arrival + 1e-3),  # a millisecond after its arrival
    ]
    # every sample is pushed at once, up to 20 s before it arrives (the USBL fixes a few s after
    # their time of validity): each waits for its arrival and is fused as in a live run
    clean = run_service(run, LocalizationConfig(), P0, seed=2)
    dirty = run_service(run, LocalizationConfig(), P0, seed=2, samples=run.samples + bad)
    health, before = dirty.service.health(), clean.service.health()
    assert health.rejected["pressure"] == before.rejected.get("pressure", {}) | {
        "invalid_time": 3,
        "future": 1,
    }
    assert health.rejected["dvl"] == before.rejected.get("dvl", {}) | {"future": 1}
    assert health.accepted == before.accepted and health.accepted["usbl"] > 10
    np.testing.assert_array_equal(dirty.error, clean.error)  # refused before any queue


def test_a_refusal_at_push_is_logged_with_the_sensor_and_reason():
    service = LocalizationService(LocalizationConfig(), [], CameraModel())
    logged: list[tuple[str, str, float]] = []
    service.rejection_listeners.append(lambda *r: logged.append(r))
    fix = UsblSample(4.0, 6.5, np.zeros(2), np.eye(2))
    service.push(replace(fix, t_arrival=NAN))
    service.push(replace(fix, t_valid=7.0))
    service.push(fix)  # 2.5 s late by design: valid before it arrived, not after
    service.advance(10.0)  # not initialized: the good fix is refused only as such
    refused = [("invalid_time", 4.0), ("future", 7.0), ("uninitialized", 4.0)]
    assert logged == [("usbl", reason, t) for reason, t in refused]
    assert service.health().rejected == {
        "usbl": {"invalid_time": 1, "future": 1, "uninitialized": 1}
    }


def test_malformed_samples_are_refused_when_pushed_and_change_nothing():
    """An audit: text for a pressure, two DVL components for three, a sigma of None reached
    the filter's arithmetic and raised there (a TypeError, a broadcast ValueError), uncounted."""
    run = generate(5, NavScenario(duration=20.0))
    pressure, dvl = run.of_type(PressureSample), run.of_type(DvlSample)
    usbl = run.of_type(UsblSample)
    bad = [
        replace(pressure[100], pressure="101325"),
        replace(pressure[110], pressure=None),
        replace(pressure[120], t_valid="1.0"),
        replace(dvl[40], velocity=np.zeros(2)),
        replace(dvl[41], sigma=None),
        replace(dvl[42], bottom_lock="yes"),
        replace(usbl[3], covariance=np.eye(3)),
    ]
    clean = run_service(run, LocalizationConfig(), P0, seed=2)
    dirty = run_service(run, LocalizationConfig(), P0, seed=2, samples=run.samples + bad)
    health, before = dirty.service.health(), clean.service.health()
    for sensor, n in (("pressure", 3), ("dvl", 3), ("usbl", 1)):
        assert health.rejected[sensor] == before.rejected.get(sensor, {}) | {"malformed": n}
    assert health.accepted == before.accepted
    np.testing.assert_array_equal(dirty.error, clean.error)


def test_an_object_that_is_no_sensor_sample_is_the_callers_error():
    service = LocalizationService(LocalizationConfig(), [], CameraModel())
    for thing in ("hello", Sample(1.0, 1.0)):
        with pytest.raises(TypeError, match="not a sensor sample the estimator fuses"):
            service.push(thing)


def test_an_invalid_sample_does_not_use_up_its_time_or_move_the_filter():
    """An audit: a NaN copy pushed before each genuine USBL fix, pressure or DVL sample had the
    filter predict to its time and mark that time used, so every genuine one was refused as a
    duplicate (all 34 fixes of a run) and the estimate moved."""
    run = generate(5, NavScenario(duration=20.0))
    kinds = {
        "usbl": (UsblSample, "position", np.array([NAN, 0.0])),
        "pressure": (PressureSample, "pressure", NAN),
        "dvl": (DvlSample, "velocity", np.array([NAN, 0.0, 0.0])),
    }
    clean = run_service(run, LocalizationConfig(), P0, seed=2)
    before = clean.service.health()
    for sensor, (cls, name, value) in kinds.items():
        copies = [replace(s, **{name: value}) for s in run.of_type(cls)]
        dirty = run_service(run, LocalizationConfig(), P0, seed=2, samples=copies + run.samples)
        health = dirty.service.health()
        # one copy refused for each genuine sample that arrived within the run
        arrived = before.accepted[sensor] + sum(before.rejected.get(sensor, {}).values())
        assert health.rejected[sensor] == before.rejected.get(sensor, {}) | {"invalid": arrived}, (
            sensor
        )
        assert health.accepted == before.accepted, sensor
        np.testing.assert_array_equal(dirty.error, clean.error)


def test_numbers_the_arithmetic_cannot_carry_are_refused_and_counted_not_raised():
    """An audit: finite samples raised inside advance() — a DVL σ of 1e160 (its square
    overflows), fixes 1e9 m out (accepted by the consensus, then a Cholesky failure), tag
    corners with a σ of 1e-6 px (a Cholesky failure) — and replay exited 3."""
    run = generate(5, NavScenario(duration=20.0))
    clean = run_service(run, LocalizationConfig(), P0, seed=2)
    before = clean.service.health()
    far = [replace(s, position=np.array([1e9, 1e9])) for s in run.of_type(UsblSample)]
    wide = [replace(s, sigma=1e160) for s in run.of_type(DvlSample)[:20]]
    others = [s for s in run.samples if not isinstance(s, (UsblSample, CameraSample))]
    sharp = [
        replace(s, tags=[replace(o, sigma_px=1e-6) for o in s.tags])
        for s in run.of_type(CameraSample)
    ]
    dirty = run_service(run, LocalizationConfig(), P0, seed=2, samples=others + far + sharp + wide)
    health = dirty.service.health()
    arrived = before.accepted["usbl"] + sum(before.rejected.get("usbl", {}).values())
    assert health.rejected["usbl"] == {"out_of_range": arrived}
    assert health.rejected["dvl"]["invalid"] == len(wide)
    # such corners make S singular to float64 in nearly every frame: refused whole, counted
    assert health.rejected["camera"]["numerical"] > 0.9 * before.accepted["camera"]
    assert np.isfinite(dirty.error).all()
    # without the fixes, and with camera updates refused whole, it stays near the clean run
    assert np.abs(dirty.error).max() < 10 * np.abs(clean.error).max() + 0.5


def test_a_ping_without_bottom_lock_is_counted_as_no_lock_not_invalid():
    """Its NaN velocity is what a DVL without lock reports, by contract: an audit found every
    such ping of a dropout counted as 'invalid' (not finite) and 'no_bottom_lock' never used."""
    run = generate(5, NavScenario(duration=20.0))
    lost = {
        id(s)
        for s in run.of_type(DvlSample)
        if 8.0 <= s.t_valid < 12.0  # a 4 s dropout
    }
    samples = [
        replace(s, velocity=np.full(3, NAN), bottom_lock=False, altitude=NAN)
        if id(s) in lost
        else s
        for s in run.samples
    ]
    health = run_service(run, LocalizationConfig(), P0, seed=2, samples=samples).service.health()
    assert health.rejected["dvl"] == {"no_bottom_lock": len(lost)} and len(lost) > 10
