"""Benchmark: our manifold UKF's IMU predict and DVL update against filterpy's, same run.

Both filters carry the same INS state (``NAV_DIM``, 29 dimensions) and run the same strapdown
model and DVL model.  filterpy's UnscentedKalmanFilter needs a flat vector, so its state stores
the attitude as a rotation vector and calls our mechanisation once per sigma point (that is how
filterpy is used: its fx/hx take one state); ours calls it once for the whole batch of sigma
points.

    .venv/bin/python benchmarks/bench_ukf.py [--steps N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from icedock.contracts import euler_to_matrix
from icedock.estimation import so3
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.filter import NavFilter
from icedock.estimation.ins import NAV_DIM, NavState, ProcessNoise, mechanize
from icedock.estimation.ukf import ManifoldUKF
from icedock.estimation.updates import dvl_model

GYRO, ACCEL, DT = np.array([0.01, -0.02, 0.05]), np.array([0.05, 0.02, -9.81]), 0.01
DVL_Z, DVL_R = np.array([0.3, 0.01, 0.0]), np.eye(3) * 1e-4


def flat_to_state(v: np.ndarray) -> NavState:
    return NavState(
        so3.exp(v[None, 3:6]),
        np.concatenate([v[:3], v[6:]])[None],
        np.zeros((1, 0, 3)),
        np.zeros((1, 0, 3, 3)),
    )


def state_to_flat(x: NavState) -> np.ndarray:
    e = x.e[0]
    return np.concatenate([e[:3], so3.log(x.c[:1])[0], e[3:]])


def filterpy_ukf(cfg: LocalizationConfig, x0: NavState, p0: np.ndarray) -> UnscentedKalmanFilter:
    def fx(v, dt):
        return state_to_flat(mechanize(flat_to_state(v), GYRO, ACCEL, dt))

    h_dvl = dvl_model(GYRO, np.zeros(3))

    def hx(v):
        return h_dvl(flat_to_state(v))[0]

    points = MerweScaledSigmaPoints(NAV_DIM, cfg.ukf.alpha, cfg.ukf.beta, cfg.ukf.kappa)
    ukf = UnscentedKalmanFilter(NAV_DIM, 3, DT, hx, fx, points)
    ukf.x, ukf.P, ukf.Q, ukf.R = (
        state_to_flat(x0),
        p0.copy(),
        ProcessNoise(cfg.imu, cfg.pressure)(DT),
        DVL_R,
    )
    return ukf


def timed(fn, steps: int) -> float:
    fn()  # warm up
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    cfg = LocalizationConfig()
    x0 = NavState.single(euler_to_matrix(0.05, -0.03, 2.0), [1.0, 2.0, 3.0], [0.3, 0.0, 0.0])
    p0 = np.diag(
        [0.1] * 3
        + [1e-3] * 3
        + [1e-3] * 3
        + [1e-7] * 3
        + [1e-4] * 3
        + [100.0, 4.0]
        + [2.5e-3] * 2
        + [3e-6]
        + [1e-5] * 3
        + [1e-6]
        + [1e-5] * 3
        + [1e-2] * 2
    )  # ..., offset Pa², its rate (Pa/s)², the USBL, DVL and camera calibrations, the current

    ours = NavFilter(
        ManifoldUKF(cfg.ukf.alpha, cfg.ukf.beta, cfg.ukf.kappa),
        ProcessNoise(cfg.imu, cfg.pressure),
        0.0,
        x0,
        p0,
    )
    ref = filterpy_ukf(cfg, x0, p0)

    def ours_dvl():
        innov, a = ours.innovation(dvl_model(GYRO, np.zeros(3)), DVL_Z, DVL_R)
        ours.correct(innov, a)

    def ref_dvl():
        ref.compute_process_sigmas(DT, fx=lambda v, dt: v)  # sigma points of the current (x, P)
        ref.update(DVL_Z)

    rows = []
    for name, a, b, steps in [
        ("IMU predict", lambda: ours.predict(GYRO, ACCEL, DT), ref.predict, args.steps),
        ("DVL update", ours_dvl, ref_dvl, args.steps // 4),
    ]:
        t_ours, t_ref = timed(a, steps), timed(b, max(steps // 10, 20))
        rows.append((name, t_ours, t_ref))
    print(f"state dimension {NAV_DIM}, {2 * NAV_DIM + 1} sigma points")
    print(f"{'step':<14}{'icedock':>12}{'filterpy':>12}{'speed-up':>10}")
    for name, t_ours, t_ref in rows:
        print(f"{name:<14}{t_ours * 1e3:>9.3f} ms{t_ref * 1e3:>9.3f} ms{t_ref / t_ours:>9.1f}×")


if __name__ == "__main__":
    main()
