"""``icedock replay``: the localization service alone over a sensor log, no simulator.

The service is built from the log's setup (:class:`~icedock.estimation.service.LocalizationSetup`),
with another aiding set or configuration if asked, and given the log's events in their order:
each sample as it arrived, and at each control step of the run ``advance`` and ``estimate``,
as the vehicle did.  With the run's own configuration the estimate is the run's, to the bit
(:attr:`Replay.max_difference_m` says by how much it is not).

Metrics against truth (evaluation only: truth is in the log on its own channel) and against
the USBL fixes, the paper's pseudo-truth for Table I, each fix compared with the estimate at
its time of validity.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from icedock.app.sensor_log import Log, Step
from icedock.contracts import ImuSample, PoseEstimate, UsblSample, matrix_to_euler, wrap_angle
from icedock.estimation import so3
from icedock.estimation.config import LocalizationConfig, with_rig
from icedock.estimation.service import AIDING, sensor_name

NO_TRUTH = (np.nan, np.nan, np.nan)  # a step of a bag without a truth topic

# the command line's names of the aiding sets (the paper's Table I rows)
AIDING_SETS = {"dr": "dead_reckoning", "markers": "markers", "usbl": "usbl", "full": "full"}


@dataclass
class Replay:
    """The replayed estimate at every control step, with the logged truth and run estimate."""

    t: np.ndarray  # (K,)
    position: np.ndarray  # (K, 3) estimate
    heading: np.ndarray  # (K,) rad
    truth_position: np.ndarray  # (K, 3), NaN at steps without truth (a bag without its topic)
    truth_heading: np.ndarray  # (K,), NaN likewise
    nees: np.ndarray  # (K,) over (δp, δθ, δv), 9 dof; NaN likewise
    sigma_position: np.ndarray  # (K, 3) 1σ
    fixes: list[UsblSample]  # every USBL fix in the log (used or not)
    max_difference_m: float | None  # from the run's own logged estimate (None: not logged)
    jumps: np.ndarray  # (K,) m: horizontal step of the estimate beyond its own motion, per step
    at_usbl: np.ndarray  # (K,) bool: a USBL fix was fused in this step
    # per sensor, as the run summary names them: samples in the log, fused_by_estimator,
    # rejected {reason: n}
    sensors: dict[str, dict[str, Any]]

    def jump_stats(self) -> dict[str, dict[str, float | int | None]]:
        """The estimate's horizontal steps (mm) beyond its own velocity × Δt: at steps that fused
        a USBL fix, and at the others (the paper's jitter at each USBL arrival)."""

        def mm(x: np.ndarray) -> dict[str, float | int | None]:
            return {"n": int(len(x)), **_stats(x, ("p50", "p95", "max"), scale=1e3, digits=3)}

        inner = np.arange(len(self.jumps)) > 0
        return {
            "at_usbl": mm(self.jumps[inner & self.at_usbl]),
            "between": mm(self.jumps[inner & ~self.at_usbl]),
        }

    def errors(self) -> np.ndarray:
        """|truth − estimate| (m, 3-D) at every step (NaN without truth)."""
        return np.linalg.norm(self.truth_position - self.position, axis=1)

    def fix_errors(self) -> np.ndarray:
        """Horizontal distance (m) of each fix from the estimate at the fix's time of validity
        (linear between control steps): the paper's error against USBL pseudo-truth.  Each fix
        counts once (a repeated message is one fix), the filter's outliers too; a fix without a
        finite time or position, or valid outside the replayed steps (the rest), is none."""
        unique = {(f.t_valid, *np.asarray(f.position, float)) for f in self.fixes}
        fixes = np.array(sorted(u for u in unique if np.all(np.isfinite(u)))).reshape(-1, 3)
        tv = fixes[:, 0]
        fixes = fixes[(tv >= self.t[0]) & (tv <= self.t[-1])] if len(self.t) else fixes[:0]
        north = np.interp(fixes[:, 0], self.t, self.position[:, 0]) if len(fixes) else []
        east = np.interp(fixes[:, 0], self.t, self.position[:, 1]) if len(fixes) else []
        return np.hypot(fixes[:, 1] - north, fixes[:, 2] - east)

    def heading_errors(self) -> np.ndarray:
        """|truth − estimate| of the heading (deg) at every step (NaN without truth)."""
        return np.rad2deg(np.abs(wrap_angle(self.truth_heading - self.heading)))

    def metrics(self) -> dict[str, Any]:
        """The figures of one aiding set: errors against truth and fixes, heading, NEES."""
        known = np.isfinite(self.truth_heading)  # the steps with truth
        heading = self.heading_errors()[known]
        path = self.truth_position[known]
        path_m = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        errors = self.errors()[known]
        fix_errors = self.fix_errors()
        return {
            "truth": _stats(errors),
            "path_length_m": round(path_m, 1) if known.any() else None,  # truth's: none
            # the drift figure: the largest error per km of the path travelled (truth's)
            "max_error_per_km": round(float(errors.max()) / (path_m / 1000.0), 3)
            if path_m > 0.0 and len(errors)
            else None,
            "usbl_fixes": {"n": len(fix_errors), **_stats(fix_errors)},
            "heading_deg": _stats(heading),
            "nees_mean": round(float(np.mean(self.nees[known])), 3) if known.any() else None,
            "nees_dof": 9,
            "steps": len(self.t),
            "truth_steps": int(known.sum()),  # fewer than steps: truth's figures cover these
            "position_step_mm": self.jump_stats(),
            "max_difference_from_run_m": self.max_difference_m,
            "sensors": self.sensors,
        }


_FIGURES: dict[str, Callable[[np.ndarray], Any]] = {
    "mean": np.mean,
    "std": np.std,
    "max": np.max,
    "p50": lambda x: np.percentile(x, 50),
    "p95": lambda x: np.percentile(x, 95),
}


def _stats(
    x: np.ndarray,
    keys: tuple[str, ...] = ("mean", "std", "max", "p50", "p95"),
    scale: float = 1.0,
    digits: int = 4,
) -> dict[str, float | None]:
    """The figures ``keys`` of ``x`` × ``scale``, rounded (None for an empty series)."""
    return {k: round(scale * float(_FIGURES[k](x)), digits) if len(x) else None for k in keys}


def _nees(est: PoseEstimate, truth: dict[str, Any]) -> float:
    c_true = np.array(truth["c_b_n"], np.float64)
    error = np.concatenate(
        [
            np.array(truth["position"], np.float64) - est.position,
            so3.log(c_true @ est.c_b_n.T),  # left, navigation-frame attitude error
            np.array(truth["velocity_n"], np.float64) - est.c_b_n @ est.velocity_b,
        ]
    )
    return float(error @ np.linalg.solve(est.covariance, error))


def replay(log: Log, aiding: str | None = None, config: LocalizationConfig | None = None) -> Replay:
    """Run the service over ``log``: the log's configuration, or ``config`` on the log's rig
    (its DVL lever arm and IMU rate), with ``aiding`` (a Table I name: dr, markers, usbl,
    full) if given."""
    logged = log.setup.config
    cfg = logged if config is None else with_rig(config, logged.dvl.position_b, logged.imu.rate)
    if aiding is not None:
        cfg = dataclasses.replace(cfg, aiding=AIDING_SETS[aiding])  # type: ignore[arg-type]
    service = dataclasses.replace(log.setup, config=cfg).build(log.start_s)
    # per control step: what the metrics need, not the estimate itself (its covariance and
    # the rest would hold a survey's ~100 000 steps in memory for nothing)
    rows: list[tuple[float, np.ndarray, float, np.ndarray, np.ndarray, float, bool]] = []
    truth_rows: list[tuple[Any, ...]] = []
    differences: list[float] = []
    fixes: list[UsblSample] = []
    samples: Counter[str] = Counter()
    fused: list[bool] = [False]  # a USBL fix fused since the last step
    service.listeners.append(
        lambda e: fused.__setitem__(0, fused[0] or (e.sensor == "usbl" and e.accepted))
    )
    for event in log.events:
        if isinstance(event, Step):
            service.advance(event.t)
            est, truth = service.estimate(), event.truth
            rows.append(
                (
                    event.t,
                    est.position,
                    matrix_to_euler(est.c_b_n)[2],
                    est.c_b_n @ est.velocity_b,
                    np.sqrt(np.diag(est.covariance)[:3]),
                    np.nan if truth is None else _nees(est, truth),
                    fused[0],
                )
            )
            truth_rows.append(
                (NO_TRUTH, np.nan)
                if truth is None
                else (truth["position"], matrix_to_euler(np.asarray(truth["c_b_n"]))[2])
            )
            if "position" in event.estimate:  # the run's own estimate (a bag has none)
                differences.append(
                    float(np.max(np.abs(est.position - np.asarray(event.estimate["position"]))))
                )
            fused[0] = False
        elif isinstance(event, ImuSample) or type(event) in AIDING:
            service.push(event)
            samples[sensor_name(event)] += 1
            if isinstance(event, UsblSample):
                fixes.append(event)
    columns = list(zip(*rows)) or [()] * 7  # a bag whose steps all fall in the rest has none
    times, positions, heading, velocity, sigma, nees, at_usbl = columns
    est_positions = np.array(positions, np.float64).reshape(-1, 3)
    times_a = np.array(times)
    velocity_a = np.array(velocity).reshape(-1, 3)
    jumps = np.zeros(len(rows))
    if len(rows) > 1:
        motion = 0.5 * (velocity_a[1:] + velocity_a[:-1]) * np.diff(times_a)[:, None]
        jumps[1:] = np.linalg.norm((np.diff(est_positions, axis=0) - motion)[:, :2], axis=1)
    health = service.health()
    return Replay(
        t=times_a,
        position=est_positions,
        heading=np.array(heading),
        truth_position=np.array([p for p, _ in truth_rows], np.float64).reshape(-1, 3),
        truth_heading=np.array([h for _, h in truth_rows]),
        nees=np.array(nees),
        sigma_position=np.array(sigma).reshape(-1, 3),
        fixes=fixes,
        max_difference_m=max(differences, default=None),
        jumps=jumps,
        at_usbl=np.array(at_usbl, bool),
        sensors={
            name: {
                "samples": n,
                "fused_by_estimator": health.accepted.get(name, 0),
                "rejected": dict(health.rejected.get(name, {})),
            }
            for name, n in samples.items()
        },
    )


# --------------------------------------------------------------------------- Table I
# the paper's Table I (m, against USBL pseudo-truth on the Abisko under-ice dataset)
PAPER_TABLE_I = {
    "dr": {"mean": 5.2759, "std": 4.6931, "max": 16.04568},
    "markers": {"mean": 3.1603, "std": 2.1335, "max": 8.7491},
    "usbl": {"mean": 0.6487, "std": 0.9040, "max": 5.6105},
    "full": {"mean": 0.6760, "std": 0.9180, "max": 5.8587},
}
SET_NAMES = {
    "dr": "Dead Reckoning",
    "markers": "Dead Reckoning + Markers",
    "usbl": "Dead Reckoning + USBL",
    "full": "Full Localization",
}


_held: list[Log] = []  # a worker's log, read or given once rather than sent with each set


def _hold(log: Log | Callable[[], Log]) -> None:
    _held.append(log if isinstance(log, Log) else log())


def _replay_held(aiding: str) -> Replay:
    return replay(_held[0], aiding)


def evaluate(
    log: Log | Callable[[], Log], workers: int = 1
) -> tuple[dict[str, dict[str, Any]], dict[str, Replay]]:
    """Table I over one log: each aiding set replayed, and its metrics.  The sets are
    independent and each replay is deterministic, so ``workers`` processes give the same table
    in a fraction of the time.  ``log`` is the log, or a function that reads it: spawned
    workers then each read their own copy, and the caller need hold none (on the full survey's
    log, two workers took 2.06 GB in all so, 3.48 GB with the log sent to them by pickle)."""
    if workers <= 1:
        one = log if isinstance(log, Log) else log()
        replays = {name: replay(one, name) for name in AIDING_SETS}
    else:
        with ProcessPoolExecutor(
            min(workers, len(AIDING_SETS)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_hold,
            initargs=(log,),
        ) as pool:
            order = list(reversed(AIDING_SETS))  # the most aided first: they take longest
            done = dict(zip(order, pool.map(_replay_held, order)))
        replays = {name: done[name] for name in AIDING_SETS}
    return {name: r.metrics() for name, r in replays.items()}, replays


def _cell(x: float | None, digits: int) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def table_markdown(table: dict[str, dict[str, Any]], log_name: str) -> str:
    """Table I as Markdown, beside the paper's figures."""

    def cells(stats: dict[str, Any]) -> str:
        return " | ".join(_cell(stats[k], 3) for k in ("mean", "std", "max"))

    lines = [
        f"# Table I on `{log_name}`",
        "",
        "Position error in m: against truth, and against the USBL fixes (the paper's",
        "pseudo-truth, each fix against the estimate at its time of validity). The paper's figures",
        "are against USBL on the Abisko under-ice dataset.",
        "",
        "| version | truth: mean | std | max | USBL fixes: mean | std | max | heading mean (°) |"
        " NEES (9 dof) | the paper: mean | std | max |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, m in table.items():
        paper = PAPER_TABLE_I[name]
        lines.append(
            f"| {SET_NAMES[name]} | {cells(m['truth'])} | {cells(m['usbl_fixes'])} | "
            f"{_cell(m['heading_deg']['mean'], 2)} | {_cell(m['nees_mean'], 1)} | "
            f"{paper['mean']} | {paper['std']} | {paper['max']} |"
        )
    covered = {(m["truth_steps"], m["steps"]) for m in table.values()}
    if any(known < steps for known, steps in covered):
        known, steps = min(covered)
        lines += [
            "",
            f"Truth covers {known} of the {steps} control steps (the log's truth has gaps, or"
            " none): the truth columns, the heading and NEES are over those steps only.",
        ]
    dr = table.get("dr", {})
    if dr.get("max_error_per_km") is not None:
        lines += [
            "",
            f"Path travelled: {dr['path_length_m'] / 1000.0:.2f} km. Dead reckoning's drift: "
            f"{dr['max_error_per_km']:.2f} m of largest error per km.",
        ]
    return "\n".join(lines) + "\n"


def plot_evaluation(replays: dict[str, Replay], out: Path) -> None:
    """fig5.png (top view of the four estimates, truth and the fixes, like the paper's fig. 5)
    and errors.png (position and heading error against time, per set)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    any_run = next(iter(replays.values()))
    fig, ax = plt.subplots(figsize=(8, 7))
    ax.plot(any_run.truth_position[:, 1], any_run.truth_position[:, 0], "k-", lw=2, label="truth")
    for name, r in replays.items():
        ax.plot(r.position[:, 1], r.position[:, 0], lw=1, label=SET_NAMES[name])
    if any_run.fixes:
        fixes = np.array([f.position for f in any_run.fixes])
        ax.plot(fixes[:, 1], fixes[:, 0], ".", ms=3, color="grey", label="USBL fixes")
    ax.set(xlabel="east (m)", ylabel="north (m)", title="estimates by aiding set (cf. fig. 5)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig5.png", dpi=120)
    plt.close(fig)
    fig, (position, heading) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for name, r in replays.items():
        position.plot(r.t, r.errors(), lw=1, label=SET_NAMES[name])
        heading.plot(r.t, r.heading_errors(), lw=1, label=SET_NAMES[name])
    position.set(ylabel="|truth − estimate| (m)", yscale="log", title="position error")
    # from 0.01°: below it the curves are only the error's sign changes
    heading.set(xlabel="t (s)", ylabel="|truth − estimate| (deg)", yscale="log", ylim=(1e-2, None))
    heading.set_title("heading error")
    position.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "errors.png", dpi=120)
    plt.close(fig)
