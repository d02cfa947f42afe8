"""Monte-Carlo consistency of the full filter on synthetic data, with tag calibration errors.

Bounds (Bar-Shalom, Li & Kirubarajan, ch. 5.4): over R independent runs, R·ANEES at an epoch is
χ²(9R) for the 9 pose states, and R·ANIS of an update type is χ²(dR) for measurements of
dimension d.  The 95 % interval of an epoch's average is [χ²₀.₀₂₅(nR), χ²₀.₉₇₅(nR)] / R; at
least 90 % of epochs must fall inside — or, where there are few epochs (the USBL's 36 fixes in
40 s), no more outside than a consistent filter leaves there by chance in 999 cases of 1000
(the binomial quantile of 5 % outside, 7 of 36).  "90 %" alone allows 3 of 36, and a
consistent filter has 4 or more outside 10 % of the time, in each of the six checks a test
makes.  The time average of identically distributed,
correlated epoch averages has no more variance than one epoch, so the same interval is a
conservative 95 % bound for it, which is what is asserted for the time average.

Each run flies its own path (the trajectory's phases drawn per seed): a rendered camera errs
the same way at the same pose, so runs over one path would share their corner errors, and the
bounds, which assume independent runs, would not hold for a consistent filter.

The default run uses 12 runs; ``-m slow`` runs the 50 of the acceptance criterion, and the same
checks on rendered detections (MuJoCo images, OpenCV's detector).  The same runs with the
paper's per-frame marker augmentation must fail the NEES bound (overconfidence).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace

import numpy as np
import pytest
from icedock.estimation.config import LocalizationConfig
from scipy.stats import binom, chi2
from synthetic_nav import NavScenario, generate, run_service

P0 = np.diag([0.1**2] * 3 + [np.deg2rad(0.5) ** 2] * 2 + [np.deg2rad(2.0) ** 2] + [0.02**2] * 3)
SCENARIO = NavScenario(duration=40.0, vary_trajectory=True)


def bounds(dof: int, runs: int, probability: float = 0.95) -> tuple[float, float]:
    a = (1.0 - probability) / 2.0
    return chi2.ppf(a, dof * runs) / runs, chi2.ppf(1.0 - a, dof * runs) / runs


def monte_carlo(runs: int, mode: str = "schmidt", scenario: NavScenario = SCENARIO):
    cfg = LocalizationConfig(aiding="full")
    cfg = replace(cfg, markers=replace(cfg.markers, mode=mode))
    nees, nis = (
        [],
        defaultdict(lambda: defaultdict(list)),
    )  # nis[sensor][t_valid] -> per-run NIS/dof
    for seed in range(runs):
        result = run_service(generate(1000 + seed, scenario), cfg, P0, seed=seed)
        nees.append(result.nees)
        for ev in result.events:
            nis[ev.sensor][round(ev.t_valid, 6)].append((ev.nis, ev.dof))
    return np.array(nees), nis


def enough_inside(inside: np.ndarray) -> bool:
    """Whether few enough epochs fall outside their 95 % interval (see the module docstring)."""
    n = len(inside)
    allowed = max(np.floor(0.1 * n), binom.ppf(0.999, n, 0.05))
    return bool(n - inside.sum() <= allowed)


def check_nees(nees: np.ndarray, runs: int) -> tuple[float, np.ndarray, float, float]:
    lo, hi = bounds(9, runs)
    per_epoch = nees.mean(axis=0)
    return per_epoch.mean(), (per_epoch >= lo) & (per_epoch <= hi), lo, hi


SENSORS = ("dvl", "pressure", "usbl", "camera")


def nis_per_epoch(nis, sensor: str, runs: int) -> tuple[np.ndarray, float, float]:
    """A sensor's NIS averaged over the runs at each epoch, with its 95 % interval."""
    # Epochs where every run evaluated the measurement (camera: all runs saw tags).
    epochs = [v for v in nis[sensor].values() if len(v) == runs]
    assert len(epochs) > 10, sensor
    # Camera frames see different numbers of tags per run: normalise NIS by dof per run
    # and bound with the smallest dof (the widest interval).
    dof = min(d for v in epochs for _, d in v)
    lo, hi = bounds(dof, runs)
    return np.array([np.mean([n / d for n, d in v]) for v in epochs]) * dof, lo, hi


def check_all(runs: int, result=None) -> None:
    """NEES and every sensor's NIS inside their bounds, on average and at enough epochs."""
    nees, nis = monte_carlo(runs) if result is None else result
    mean, inside, lo, hi = check_nees(nees, runs)
    assert lo <= mean <= hi, f"time-averaged NEES {mean:.2f} outside [{lo:.2f}, {hi:.2f}]"
    assert enough_inside(inside), f"only {inside.mean():.0%} of epochs inside the NEES bounds"
    for sensor in SENSORS:
        per_epoch, lo, hi = nis_per_epoch(nis, sensor, runs)
        assert lo <= per_epoch.mean() <= hi, (
            f"{sensor}: time-averaged NIS {per_epoch.mean():.2f} outside [{lo:.2f}, {hi:.2f}]"
        )
        inside = (per_epoch >= lo) & (per_epoch <= hi)
        assert enough_inside(inside), (
            f"{sensor}: only {inside.sum()} of {len(inside)} epochs inside the NIS bounds"
        )


def test_consistent_over_12_runs():
    check_all(12)


@pytest.mark.slow
def test_consistent_over_50_runs():
    check_all(50)


RENDERED_RUNS = 12


@pytest.fixture(scope="module")
def rendered():
    """The Monte Carlo with the tags rendered by MuJoCo and detected by OpenCV (its corner
    errors, misses and per-frame detection order) instead of corners drawn from the detector
    model."""
    return monte_carlo(
        RENDERED_RUNS, scenario=replace(SCENARIO, duration=20.0, camera_source="rendered")
    )


@pytest.mark.slow
def test_consistent_with_rendered_detections(rendered):
    """NEES, and every NIS on average and at enough epochs."""
    check_all(RENDERED_RUNS, rendered)


@pytest.mark.slow
def test_per_frame_marker_augmentation_is_overconfident():
    """The paper's augment-then-marginalise re-uses the prior each frame: NEES far above the
    bound."""
    runs = 6
    nees, _ = monte_carlo(runs, mode="per_frame")
    mean, _, _, hi = check_nees(nees, runs)
    assert mean > 2.0 * hi, f"per-frame NEES {mean:.1f} not clearly above the bound {hi:.1f}"
