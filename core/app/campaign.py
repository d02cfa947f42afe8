"""Docking campaigns: the paper's experiment protocol (sec. V) over many series, judged by the
simulator, stored in SQLite, resumable, reported with intervals and failure classes.

A **series** is one run of a generated mission: the sequences of a waypoints file (the paper's
5 waypoints x 2 depths by default), each one undocking, visiting its waypoint, returning and
docking, back to back on one continuing estimate.  A failed sequence does not end the series
(each is wrapped in ``ForceSuccess``); the next one starts from wherever the vehicle is.

Each sequence is judged from the run's truth monitors and events, never by hand: its window is
its SubTree's RUNNING → SUCCESS/FAILURE events, its attempts the judge's attempt records in the
window, and it succeeded when its last attempt was docked in truth *and* claimed.  A failure
gets one class (:data:`FAILURE_CLASSES`, first match wins).

The parent process owns the database: a series' rows are written in one transaction when its
result arrives, so a killed campaign never leaves half a series, and a restart with the same
``--out`` skips the series already stored.  Reports read only the database, so they are the
same however many workers made the rows.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import multiprocessing
import os
import re
import sqlite3
import time
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Iterable, Literal

import numpy as np
from icedock import __version__, config
from icedock.app import jsonout

Protocol = Literal["paper", "occluded"]
Config = Literal["icedock", "paper-replica"]
CONFIGS: tuple[Config, ...] = ("icedock", "paper-replica")
# a sequence's estimate error above this (m, truth - estimate) is a localization divergence: the
# funnel's mouth is 1 m across, so beyond half of it the vehicle cannot find the dock
DIVERGENCE_M = 0.5
REACHED_M = 0.05  # an attempt whose nose came this close to the goal got into the dock
SEQUENCE_BUDGET_S = 400.0  # simulated seconds a sequence may take before the series times out
TRACK_EVERY_S = 0.5  # the stored trajectory's sampling, s of simulated time
SCENARIO = "basin:docked"  # every series starts and ends in the dock
# a series whose run could not be set up on its node (no OpenGL there, ...) never flew: it is
# not stored, so a resume once that is fixed flies it (a stored internal_error would be final)
NOT_STARTED = "not_started"

# failure classes, in the order they are tested (the first that fits is the failure's class)
FAILURE_CLASSES = (
    "internal_error",  # the run raised
    "false_claim",  # the tree claimed docked, the simulator did not confirm it
    "thruster_failure",  # a thruster_failure fault was active in the sequence
    "localization_divergence",  # the estimate's error passed DIVERGENCE_M while docking
    "stuck_undetected",  # caught on an arm (never reached the end stop), no attempt "stuck"
    "stuck_detected",  # an attempt ended "stuck" (detected, backed out), yet no docking
    "score_abort",  # attempts ended by a condition score below its threshold
    "timeout",  # anything else: attempts timed out, or the series ran out of time
)

# what each protocol flies: the mission whose DockWithRetries-like subtree docks, and the fault
# file it runs under (the paper's occlusion withholds every marker detection)
PROTOCOLS: dict[str, tuple[str, str, str | None]] = {
    "paper": ("basin_docking.yaml", "DockWithRetries", None),
    "occluded": ("occluded_docking.yaml", "DockBlindWithRetries", "occlude_all_tags.yaml"),
}
PAPER = {  # the paper's headline figures (sec. V), for the report
    "paper": {"n": 201, "successes": 194},
    "occluded": {"n": 76, "successes": 73},
}


# --------------------------------------------------------------------------- the series plan
@dataclass(frozen=True)
class WaypointSpec:
    """One waypoint of a series, in the dock frame (x out of the dock, y to its right), m."""

    name: str
    x: float
    y: float


@dataclass(frozen=True)
class SeriesPlan:
    """A waypoints file: every waypoint at every depth, waypoints first, is one series."""

    waypoints: list[WaypointSpec]
    depths_m: list[float] = field(default_factory=lambda: [1.5, 3.5])

    def sequences(self) -> list[tuple[WaypointSpec, float]]:
        """(waypoint, depth) of each sequence, in flying order (depth-major, as fig. 7)."""
        return [(w, d) for d in self.depths_m for w in self.waypoints]


def default_waypoints() -> Path:
    """The packaged fig. 7 series (core/app/data/fig7_series.yaml)."""
    return Path(str(resources.files("icedock.app"))) / "data" / "fig7_series.yaml"


def default_fault_cases() -> Path:
    """The packaged cases of the faults protocol (core/app/data/fault_cases.yaml)."""
    return Path(str(resources.files("icedock.app"))) / "data" / "fault_cases.yaml"


@dataclass(frozen=True)
class FaultCase:
    """One case of the faults protocol: its name, its series count and its faults' YAML."""

    name: str
    series: int
    faults_yaml: str


_CASE_FIELDS = ("name", "series", "faults")
# a case's name is its folder and fault file in OUT: a plain name, never a path
_CASE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
MAX_SERIES = 10_000  # per campaign or case: 100 000 sequences, weeks of a cluster's time


def load_fault_cases(path: Path) -> list[FaultCase]:
    """The faults protocol's cases file, every fault checked: InputError with file and line."""
    from icedock.sim.faults import parse_faults
    from ruamel.yaml import YAML

    src = config.Source(str(path))
    node = config.read_yaml(path)
    targets = fault_targets()
    cases: list[FaultCase] = []
    entries = node.get("cases") if isinstance(node, dict) else None
    if not isinstance(entries, list) or not entries:
        src.error(node, None, "expected 'cases:', a list of {name, series, faults}")
        src.raise_if_any()
    config.known_fields(node, ("cases",), src, "the cases file")
    names: set[str] = set()
    flown: list[tuple[Any, ...]] = []  # each case's faults as parsed
    for i, entry in enumerate(entries or []):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            src.error(entries, i, f"cases[{i}]: expected a mapping with a 'name'")
            continue
        config.known_fields(entry, _CASE_FIELDS, src, f"cases[{i}]")
        if not _CASE_NAME.fullmatch(entry["name"]):
            src.error(
                entry,
                "name",
                f"cases[{i}].name: {config.shown(entry['name'])} is no plain name (letters,"
                " digits, '_', '-' and '.', not first, up to 64): it names the case's files in OUT",
            )
        name = entry["name"]
        if name in names:
            src.error(entry, "name", f"cases[{i}].name: '{name}' is already a case's name")
        # each case writes OUT/faults/NAME/ and OUT/faults/NAME.yaml: 'A' and 'A.yaml' collide
        elif other := next(
            (n for n in (name.removesuffix(".yaml"), f"{name}.yaml") if n in names), None
        ):
            src.error(
                entry,
                "name",
                f"cases[{i}].name: '{name}' and case '{other}' would write one path: a case"
                " writes faults/NAME/ and faults/NAME.yaml",
            )
        names.add(name)
        series = entry.get("series", 1)
        if not isinstance(series, int) or isinstance(series, bool) or not 1 <= series <= MAX_SERIES:
            src.error(
                entry,
                "series",
                f"cases[{i}].series: a whole number 1 … {MAX_SERIES}, got {config.shown(series)}",
            )
        label, errors = f"cases[{i}].faults", len(src.diagnostics)
        faults = parse_faults(entry.get("faults"), src, targets, label, (entry, "faults"))
        if len(src.diagnostics) > errors:
            continue  # its faults are not all read: none to compare
        # compared as faults, not as text: the same fault with its keys in another order
        same = next((c for c, f in zip(cases, flown) if f == faults and c.name != name), None)
        if same is not None:  # a series is keyed by what it flies: the two would be one
            src.error(entry, "faults", f"{label}: the same faults as case '{same.name}'")
        text = _yaml_text(YAML(), entry.get("faults") or [])
        cases.append(FaultCase(name, series if isinstance(series, int) else 1, text))
        flown.append(faults)
    src.raise_if_any()
    return cases


def _yaml_text(yaml: Any, data: Any) -> str:
    import io

    buf = io.StringIO()
    yaml.dump(data, buf)
    return buf.getvalue()


MIN_DEPTH_M = 0.3  # the least depth of a sequence's waypoint: the hull under the surface


def load_plan(path: Path) -> SeriesPlan:
    """A waypoints file, checked: InputError with file and line of each entry wrong, all at
    once.  Every waypoint at every depth, placed through the dock of the scenario the series fly
    (dock frame, depth below the surface), must lie in its water."""
    src = config.Source(str(path))
    node = config.read_yaml(path)
    plan = config.build(SeriesPlan, node, src)
    if isinstance(node, dict):
        _check_places(node, src)
    src.diagnostics.sort(key=lambda d: (d.line, d.column))  # in the file's order
    src.raise_if_any()
    return plan


def _number(value: Any) -> float | None:
    """``value`` as the loader takes a number, or None (the loader reports it)."""
    try:
        return config.check_scalar(float, value)
    except config.ValueTypeError:
        return None


def _check_places(node: Any, src: config.Source) -> None:
    """The waypoints file's entries against the series' scenario, each at its own line."""
    from icedock.sim.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    _check_waypoints(node, src, scenario, _checked_depths(node, src, scenario))


def _checked_depths(node: Any, src: config.Source, scenario: Any) -> list[float]:
    """The file's depths in the scenario's water; the others reported at their entries."""
    entries = node.get("depths_m", SeriesPlan([]).depths_m)
    if not isinstance(entries, list):
        return []  # the loader says what it is instead
    if not entries:
        src.error(node, "depths_m", "'depths_m' is empty: a series needs at least one depth")
    depths = []
    for i, value in enumerate(entries):
        depth = _number(value)
        if depth is None:
            continue
        # tried below the docking goal: a column of water every series flies through
        outside = scenario.outside_water([*scenario.dock.position[:2], depth])
        if depth < MIN_DEPTH_M:
            why = f"a sequence flies at least {MIN_DEPTH_M} m deep"
            src.error(entries, i, f"depths_m[{i}]: {depth:g} m: {why}")
        elif outside is not None:
            src.error(entries, i, f"depths_m[{i}]: {depth:g} m is outside {outside}")
        else:
            depths.append(depth)
    return depths


def _check_waypoints(node: Any, src: config.Source, scenario: Any, depths: list[float]) -> None:
    """Each waypoint at each of ``depths``, placed through the scenario's dock, in its water;
    names unique."""
    entries = node.get("waypoints")
    if not isinstance(entries, list):
        return  # the loader says what it is instead
    if not entries:
        src.error(node, "waypoints", "'waypoints' is empty: a series needs at least one")
    names: set[str] = set()
    for i, w in enumerate(entries):
        if not isinstance(w, dict):
            continue
        name = w.get("name")
        if isinstance(name, str):
            if not name.strip():  # the report and the plots name a sequence by it
                src.error(entries, i, f"waypoints[{i}]: name {name!r} is empty")
            elif name in names:
                src.error(entries, i, f"waypoints[{i}]: name {name!r} is used twice")
            names.add(name)
        x, y = _number(w.get("x")), _number(w.get("y"))
        if x is None or y is None:
            continue
        for depth in depths:
            p_ned = [*scenario.dock.to_nav([x, y, 0.0])[:2], depth]
            outside = scenario.outside_water(p_ned)
            if outside is not None:
                where = ", ".join(f"{round(v, 2) + 0.0:g}" for v in p_ned)  # no "-0"
                src.error(
                    entries,
                    i,
                    f"waypoints[{i}] ({name}): x {x:g}, y {y:g} m in the dock frame at"
                    f" {depth:g} m is NED [{where}] m, outside {outside}",
                )
                break


def series_mission(plan: SeriesPlan, protocol: str) -> str:
    """The YAML of one series under ``protocol``: each sequence a ForceSuccess-wrapped SubTree
    named ``seqNN``, so a failed one does not end the series."""
    mission, retries, _ = PROTOCOLS[protocol]
    base = Path(str(resources.files("icedock.missions"))) / mission
    lines = [
        f"scenario: {SCENARIO}",
        f"include: {json.dumps(str(base))}",
        "main: CampaignSeries",
        "trees:",
        "  CampaignSeries:",
        "    Sequence:",
    ]
    for k, (w, depth) in enumerate(plan.sequences(), start=1):
        lines += [
            "      - ForceSuccess:",
            "          child:",
            f"            SubTree: {{id: UndockVisitDock, x: {w.x}, y: {w.y}, z: {depth},"
            f" name: {sequence_name(k)}}}",
        ]
    lines += [
        "  UndockVisitDock:",
        "    Sequence:",
        "      - BackOut: {distance_m: 3.0, name: undock}",
        '      - GoToWaypoint: {x: "{x}", y: "{y}", z: "{z}", yaw_deg: 0.0, frame: dock,'
        " name: visit}",
        f"      - SubTree: {{id: {retries}}}",
    ]
    return "\n".join(lines) + "\n"


def sequence_name(k: int) -> str:
    """The SubTree name of the k-th sequence (1-based) in a series mission."""
    return f"seq{k:02d}"


# --------------------------------------------------------------------------- the campaign
@dataclass(frozen=True)
class CampaignSpec:
    """Everything that decides a campaign's results (its id is a hash of these and of the
    files' contents), and how many series to run."""

    protocol: str = "paper"
    config: str = "icedock"
    camera: str = "geometric"
    seed: int = 0
    series: int = 1
    waypoints: Path = field(default_factory=default_waypoints)
    faults: Path | None = None

    def key(self) -> str:
        """The campaign's id: the same settings, file contents and code give the same id (and
        so resume), any change a new campaign beside it in the database."""
        parts = [code_version(), self.protocol, self.config, self.camera, str(self.seed)]
        parts += [config.read_text(self.waypoints)]
        parts += [config.read_text(self.faults) if self.faults is not None else ""]
        return hashlib.sha256("\x00".join(parts).encode()).hexdigest()[:16]

    def series_seed(self, index: int) -> int:
        """Series ``index``'s run seed: its own, from the campaign seed (SeedSequence)."""
        return int(np.random.SeedSequence([self.seed, index]).generate_state(1)[0])


# the packages whose numbers a run's result depends on: another version of one can fly another
# trajectory from the same seed (contacts, solvers, the tag detector), so it is other code
RESULT_DEPENDENCIES = ("mujoco", "numpy", "scipy", "opencv-python-headless", "py_trees")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """icedock's version and a hash of its source and data files (every subpackage, wherever
    the install put it) and of the versions of RESULT_DEPENDENCIES: results made by other code
    are another campaign, never mixed into this one on resume."""
    import importlib
    from importlib.metadata import version

    digest = hashlib.sha256()
    for dependency in RESULT_DEPENDENCIES:
        digest.update(f"{dependency}=={version(dependency)}".encode())
    for name in ("icedock", "app", "behaviors", "estimation", "missions", "sim", "vehicle"):
        package = importlib.import_module(name if name == "icedock" else f"icedock.{name}")
        root = Path(str(package.__file__)).resolve().parent
        for path in sorted(root.rglob("*")):
            inner = path.relative_to(root).parents
            if path.suffix not in (".py", ".yaml", ".xml") or any(
                (root / d / "__init__.py").exists() for d in list(inner)[:-1]
            ):
                continue  # not source, or a subpackage's (hashed as its own package)
            digest.update(f"{name}:{path.relative_to(root).as_posix()}".encode())
            digest.update(path.read_bytes())
    return f"{__version__}+{digest.hexdigest()[:12]}"


def fault_targets():
    """The thrusters and tags a campaign's fault may name (its scenario's, its vehicle's)."""
    from icedock.sim.faults import FaultTargets
    from icedock.sim.scenario import load_scenario
    from icedock.vehicle.params import load_params

    return FaultTargets.of(load_scenario(SCENARIO), load_params())


def protocol_faults(protocol: str) -> Path | None:
    """The protocol's own fault file (the occluded protocol's occlusion), if it has one."""
    packaged = PROTOCOLS[protocol][2] if protocol in PROTOCOLS else None
    if packaged is None:
        return None
    return Path(str(resources.files("icedock.sim"))) / "fault_specs" / packaged


def fault_text(spec: CampaignSpec) -> str | None:
    """The faults a series runs under, as YAML: the protocol's own and the user's file's, both
    (an occluded campaign given --faults stays occluded)."""
    files = [p for p in (protocol_faults(spec.protocol), spec.faults) if p is not None]
    if len(files) < 2:
        return config.read_text(files[0]) if files else None
    from ruamel.yaml import YAML
    from ruamel.yaml.comments import CommentedSeq

    both = CommentedSeq()
    for path in files:  # each checked by load_faults already: a list, or {faults: list}
        node = config.read_yaml(path)
        both += (node.get("faults") if isinstance(node, dict) else node) or []
    text = io.StringIO()
    YAML(typ="rt").dump(both, text)
    return text.getvalue()


def localization_config(name: str):
    """The estimator the configuration names: icedock's defaults, or the paper's choices as
    far as the simulator can express them (per-frame marker augmentation, no USBL, the DVL
    jump rule of 3 m/s, no DVL water track, no end-stop switch to hold the velocity at zero in
    the dock)."""
    from icedock.estimation.config import (
        DvlConfig,
        LocalizationConfig,
        MarkerConfig,
        WaterTrackConfig,
        ZeroVelocityConfig,
    )

    if name == "icedock":
        return LocalizationConfig()
    return LocalizationConfig(
        aiding="markers",
        markers=MarkerConfig(mode="per_frame"),
        dvl=DvlConfig(jump_mps=3.0),
        water_track=WaterTrackConfig(enabled=False),
        zero_velocity=ZeroVelocityConfig(enabled=False),
    )


# --------------------------------------------------------------------------- one series (worker)
@dataclass(frozen=True)
class SeriesTask:
    """One series to fly, self-contained: texts and data, never the driver's paths, so that any
    worker (a local process, or a Ray task on another machine with icedock installed) can run
    it and gets the same result."""

    key: str  # the campaign's id
    index: int
    seed: int
    protocol: str
    config: str
    camera: str
    plan: SeriesPlan
    faults_yaml: str | None  # the fault file's text the series runs under
    record: bool  # record the series and send the recording back if a sequence failed


def series_tasks(spec: CampaignSpec, key: str, done: set[int], record: bool) -> list[SeriesTask]:
    """The tasks of ``spec``'s series not yet ``done``."""
    plan = load_plan(spec.waypoints)
    text = fault_text(spec)
    return [
        SeriesTask(
            key, i, spec.series_seed(i), spec.protocol, spec.config, spec.camera, plan, text, record
        )
        for i in range(spec.series)
        if i not in done
    ]


def stop_when_orphaned() -> Callable[[float, float, str], None] | None:
    """In a local worker, a run's progress callback that ends the worker once the campaign
    process that spawned it is gone: SIGKILLed, the campaign can neither store the series nor
    stop its pool, and the worker would fly the series to its end for no one (the scratch
    folder is still removed).  None elsewhere (a Ray task: Ray reaps its own workers)."""
    spawner = multiprocessing.parent_process()
    if spawner is None:
        return None
    parent = spawner.pid

    def check(t: float, wall: float, leaf: str) -> None:
        if os.getppid() != parent:  # re-parented to init or a subreaper
            raise SystemExit(f"the campaign (pid {parent}) is gone")

    return check


def run_series(task: SeriesTask) -> dict[str, Any]:
    """Fly ``task`` in this (worker) process: its sequences judged, and its track.  The mission
    and faults are written to a scratch folder here; with ``task.record`` the recording comes
    back as ``result["recording"]`` (bytes), only if a sequence failed."""
    import tempfile

    from icedock.app.runtime import Run, RunOptions

    t0 = time.perf_counter()
    track: list[tuple[float, float, float, float, float, float]] = []
    with tempfile.TemporaryDirectory(prefix="icedock-series-") as scratch:
        mission = Path(scratch) / f"series_{task.protocol}.yaml"
        mission.write_text(series_mission(task.plan, task.protocol), encoding="utf-8")
        faults = None
        if task.faults_yaml is not None:
            faults = Path(scratch) / "faults.yaml"
            faults.write_text(task.faults_yaml, encoding="utf-8")
        recording = Path(scratch) / "series.rrd" if task.record else None
        opts = RunOptions(
            mission=mission,
            seed=task.seed,
            faults=faults,
            camera=task.camera,  # type: ignore[arg-type]  # checked by the CLI's choice
            max_sim_time=SEQUENCE_BUDGET_S * len(task.plan.sequences()),
            localization=localization_config(task.config),
            record=recording,
        )
        try:
            run = Run(opts)
        except Exception as exc:  # not flown (no OpenGL on this node, ...): not a result
            return {**_result(task, t0), "errors": [repr(exc)]}
        next_t = [0.0]

        def sample(t: float, truth: Any, est: Any) -> None:
            if t + 1e-9 >= next_t[0]:
                next_t[0] = t + TRACK_EVERY_S
                err = float(np.linalg.norm(truth.position - est.position))
                track.append((t, *truth.position[:2], *est.position[:2], err))

        run.evaluation.listeners.append(sample)
        try:
            summary = run.execute(stop_when_orphaned())
        except Exception as exc:  # an internal error is a result, classed, not a crash
            summary = {"outcome": "error", "errors": [repr(exc)], "events": [], "attempts": []}
        sequences = judge_sequences(summary, task.plan, track, task.index)
        failed = any(s["outcome"] != "success" for s in sequences)
        kept = recording.read_bytes() if recording and failed and recording.exists() else None
    return {
        **_result(task, t0),
        "outcome": summary["outcome"],
        "sim_s": summary.get("sim_time_s", 0.0),
        "errors": summary.get("errors", []),
        "sequences": sequences,
        "track": track,
        "recording": kept,
    }


def recording_name(result: dict[str, Any]) -> str:
    """A series' recording's file: named by its campaign too, as one --out holds campaigns of
    other settings or code whose series of the same index would overwrite it."""
    return f"series_{result['index']:04d}_{result['key']}.rrd"


def _result(task: SeriesTask, t0: float) -> dict[str, Any]:
    """A series result's fields of a run that did not fly (none of its sequences judged)."""
    return {
        "key": task.key,
        "code_version": code_version(),
        "index": task.index,
        "seed": task.seed,
        "outcome": NOT_STARTED,
        "sim_s": 0.0,
        "wall_s": time.perf_counter() - t0,
        "errors": [],
        "sequences": [],
        "track": [],
        "recording": None,
    }


def judge_sequences(
    summary: dict[str, Any], plan: SeriesPlan, track: list, series: int
) -> list[dict[str, Any]]:
    """Each sequence's window, attempts, outcome and failure class, from a series summary."""
    windows: dict[str, list[float | str | None]] = {}
    for e in summary.get("events", []):
        node = e.get("node", "")
        for k in range(1, len(plan.sequences()) + 1):
            if node.endswith(f"SubTree({sequence_name(k)})"):
                window = windows.setdefault(sequence_name(k), [None, None, None])
                if e["status"] == "RUNNING" and window[0] is None:
                    window[0] = e["t"]
                elif e["status"] in ("SUCCESS", "FAILURE"):
                    window[1], window[2] = e["t"], e["status"]
    faults = summary.get("faults", [])
    out = []
    end_of_run = summary.get("sim_time_s", 0.0)
    # when the run raised (a leaf's first fault; an unstable simulation ends the run): the
    # sequences that had ended before keep their own failure class
    raised = min((e["t"] for e in summary.get("events", []) if "error" in e), default=end_of_run)
    for k, (w, depth) in enumerate(plan.sequences(), start=1):
        start, end, status = windows.get(sequence_name(k), [None, None, None])
        lo = start if isinstance(start, float | int) else math.inf
        hi = end if isinstance(end, float | int) else end_of_run
        attempts = [a for a in summary.get("attempts", []) if lo <= a["start_s"] <= hi]
        errors = [t[5] for t in track if lo <= t[0] <= hi]
        last = attempts[-1] if attempts else None
        docked = bool(last and last["claimed"] and last["truth"] and status == "SUCCESS")
        row = {
            "series": series,
            "index": k,
            "waypoint": w.name,
            "depth": depth,
            "outcome": "success" if docked else "failure",
            "failure_class": None,
            "start_s": start,
            "end_s": end,
            "docking_time_s": round(last["end_s"] - attempts[0]["start_s"], 3)
            if docked and last
            else None,
            "attempts": len(attempts),
            "max_error_m": round(max(errors), 4) if errors else None,
        }
        if not docked:
            # the estimate while docking (from 10 s before the first attempt): a transient that
            # recovered before it did not cause the failure
            since = attempts[0]["start_s"] - 10.0 if attempts else lo
            until = attempts[-1]["end_s"] if attempts else hi
            docking = [t[5] for t in track if since <= t[0] <= until]
            row["failure_class"] = _failure_class(
                summary, attempts, docking, faults, lo, hi, raised
            )
        out.append(row)
    return out


def _failure_class(summary, attempts, errors, faults, lo: float, hi: float, raised: float) -> str:
    """The first of FAILURE_CLASSES that fits a failed sequence (from ``lo`` to ``hi`` s, in a
    run that raised at ``raised`` s if its outcome is ``error``)."""
    if summary.get("outcome") == "error" and raised <= hi:
        return "internal_error"
    if any(a["claimed"] and not a["truth"] for a in attempts):
        return "false_claim"
    for f in faults:
        if f.get("type") == "thruster_failure" and f.get("start_s", 0.0) <= hi:
            if f.get("end_s") is None or f["end_s"] >= lo:
                return "thruster_failure"
    if errors and max(errors) > DIVERGENCE_M:
        return "localization_divergence"
    stuck = [a for a in attempts if a["error"] == "stuck"]
    # caught on an arm: touched one and never got the nose to the end stop (an attempt that
    # reached it and was then aborted was not stuck, whatever it brushed on the way in)
    caught = [a for a in attempts if a["arm_contact"] and a["min_distance_m"] > REACHED_M]
    if caught and not stuck:
        return "stuck_undetected"
    if stuck:
        return "stuck_detected"
    if any(a["error"].startswith("score:") for a in attempts):
        return "score_abort"
    return "timeout"


# --------------------------------------------------------------------------- the database
SCHEMA = """
CREATE TABLE IF NOT EXISTS campaigns (
    id TEXT PRIMARY KEY, protocol TEXT, config TEXT, camera TEXT, seed INTEGER,
    waypoints TEXT, faults TEXT, code_version TEXT, created REAL);
CREATE TABLE IF NOT EXISTS series (
    campaign TEXT, series INTEGER, seed INTEGER, outcome TEXT, sim_s REAL, wall_s REAL,
    errors TEXT, track TEXT, config TEXT, code_version TEXT, PRIMARY KEY (campaign, series));
CREATE TABLE IF NOT EXISTS sequences (
    campaign TEXT, series INTEGER, idx INTEGER, waypoint TEXT, depth REAL, outcome TEXT,
    failure_class TEXT, start_s REAL, end_s REAL, docking_time_s REAL, attempts INTEGER,
    max_error_m REAL, seed INTEGER, config TEXT, code_version TEXT,
    PRIMARY KEY (campaign, series, idx));
"""
# a sequence's record (report.json's and the database's, whose column for index is idx)
_SEQUENCE_COLUMNS = (
    "series",
    "index",
    "waypoint",
    "depth",
    "seed",
    "config",
    "code_version",
    "outcome",
    "failure_class",
    "start_s",
    "end_s",
    "docking_time_s",
    "attempts",
    "max_error_m",
)
# the columns a database of an earlier version lacks, and how they are filled
_ADDED = {
    "series": {
        "config TEXT": "(SELECT config FROM campaigns WHERE id = series.campaign)",
        "code_version TEXT": "(SELECT code_version FROM campaigns WHERE id = series.campaign)",
    },
    "sequences": {
        "seed INTEGER": "(SELECT seed FROM series s WHERE s.campaign = sequences.campaign"
        " AND s.series = sequences.series)",
        "config TEXT": "(SELECT config FROM campaigns WHERE id = sequences.campaign)",
        "code_version TEXT": "(SELECT code_version FROM campaigns WHERE id = sequences.campaign)",
    },
}


def _insert(db: sqlite3.Connection, table: str, row: dict[str, Any]) -> None:
    columns = ", ".join("idx" if c == "index" else c for c in row)
    db.execute(
        f"INSERT INTO {table} ({columns}) VALUES ({', '.join('?' * len(row))})", tuple(row.values())
    )


STORE_LOCK_WAIT_S = 600.0


class Store:
    """The campaign database (``campaign.sqlite``): one row per campaign, series and sequence;
    each series and sequence row carries its seed, configuration and code version."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        # a reader of the database (the docs invite queries) holds its lock while it reads:
        # wait for it rather than lose the series just flown (sqlite's default: 5 s)
        self.db = sqlite3.connect(path, timeout=STORE_LOCK_WAIT_S)
        # damage anywhere is found now, not when a finished series is to be stored
        (verdict,) = self.db.execute("PRAGMA quick_check(1)").fetchone()
        if verdict != "ok":
            raise sqlite3.DatabaseError(f"damaged: {verdict}")
        # another program's database is refused before a table is added to it
        tables = {
            r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        if tables and not {"campaigns", "series", "sequences"} <= tables:
            self.db.close()
            raise sqlite3.DatabaseError(
                f"not a campaign's: its tables are {', '.join(sorted(tables))}"
            )
        self.db.executescript(SCHEMA)
        self._upgrade()

    def _upgrade(self) -> None:
        """Bring a database of an earlier version to this schema, its rows kept: the columns it
        lacks are added and filled from its campaign and series rows."""
        # sqlite3 commits before an ALTER TABLE by itself; an explicit transaction makes the
        # upgrade all or nothing, so a kill in the middle leaves the earlier schema
        previous, self.db.isolation_level = self.db.isolation_level, None
        self.db.execute("BEGIN")
        try:
            for table, added in _ADDED.items():
                have = {r[1] for r in self.db.execute(f"PRAGMA table_info({table})")}
                if table == "sequences" and "depth_m" in have:
                    self.db.execute("ALTER TABLE sequences RENAME COLUMN depth_m TO depth")
                for declaration, value in added.items():
                    column = declaration.split()[0]
                    if column not in have:
                        self.db.execute(f"ALTER TABLE {table} ADD COLUMN {declaration}")
                        self.db.execute(f"UPDATE {table} SET {column} = {value}")
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        finally:
            self.db.isolation_level = previous

    def register(self, spec: CampaignSpec) -> str:
        """The campaign's row (made once); returns its id."""
        key = spec.key()
        with self.db:
            self.db.execute(
                "INSERT OR IGNORE INTO campaigns VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    key,
                    spec.protocol,
                    spec.config,
                    spec.camera,
                    spec.seed,
                    str(spec.waypoints),
                    str(spec.faults) if spec.faults else None,
                    code_version(),
                    time.time(),
                ),
            )
        return key

    def done(self, key: str) -> set[int]:
        """The series of campaign ``key`` already stored."""
        rows = self.db.execute("SELECT series FROM series WHERE campaign = ?", (key,))
        return {r[0] for r in rows}

    def add_series(self, key: str, result: dict[str, Any]) -> None:
        """A finished series and its sequences, in one transaction."""
        registered = self.db.execute("SELECT config FROM campaigns WHERE id = ?", (key,)).fetchone()
        if registered is None:
            raise KeyError(f"campaign {key} is not in the database (register it first)")
        labels = {
            "seed": result["seed"],
            "config": registered[0],
            "code_version": result["code_version"],
        }
        with self.db:
            _insert(
                self.db,
                "series",
                {
                    "campaign": key,
                    "series": result["index"],
                    **{c: result[c] for c in ("outcome", "sim_s", "wall_s")},
                    **labels,
                    "errors": json.dumps(result["errors"]),
                    "track": json.dumps(result["track"]),
                },
            )
            for s in result["sequences"]:  # the judged record, labelled (KeyError if short)
                row = {c: labels[c] if c in labels else s[c] for c in _SEQUENCE_COLUMNS}
                _insert(self.db, "sequences", {"campaign": key, **row})

    def sequences(self, key: str, series: Iterable[int]) -> list[dict[str, Any]]:
        """The sequences of the given series, in (series, index) order."""
        wanted = set(series)
        rows = self.db.execute(
            f"SELECT {', '.join(c if c != 'index' else 'idx' for c in _SEQUENCE_COLUMNS)} "
            "FROM sequences WHERE campaign = ? ORDER BY series, idx",
            (key,),
        )
        return [dict(zip(_SEQUENCE_COLUMNS, r)) for r in rows if r[0] in wanted]

    def tracks(self, key: str, series: Iterable[int]) -> dict[int, list]:
        """The stored trajectories (t, truth n/e, estimate n/e, error) by series."""
        rows = self.db.execute("SELECT series, track FROM series WHERE campaign = ?", (key,))
        wanted = set(series)
        return {s: json.loads(t) for s, t in rows if s in wanted}

    def close(self) -> None:
        """Close the connection."""
        self.db.close()


# --------------------------------------------------------------------------- the report
def wilson(successes: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (scipy's binomtest)."""
    from scipy.stats import binomtest

    if n == 0:
        return (0.0, 1.0)
    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method="wilson")
    return (round(float(ci.low), 6), round(float(ci.high), 6))


def newcombe(k1: int, n1: int, k2: int, n2: int) -> tuple[float, float]:
    """The 95 % interval of the difference of two success rates, k1/n1 − k2/n2 (Newcombe 1998,
    method 10: the hybrid score interval from each rate's Wilson interval)."""
    p1, p2 = k1 / n1, k2 / n2
    (l1, u1), (l2, u2) = wilson(k1, n1), wilson(k2, n2)
    d = p1 - p2
    low = d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    high = d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    return (round(low, 6), round(high, 6))


def config_comparison(spec: CampaignSpec, store: Store) -> dict[str, Any]:
    """Every configuration the database holds for this campaign's settings (the same code,
    seeds and files: ``spec`` with only the configuration changed), over the series they all
    have; see :func:`compare_configs`."""
    return compare_configs(*config_rows(spec, store))


def config_rows(spec: CampaignSpec, store: Store) -> tuple[dict[str, list[dict[str, Any]]], int]:
    """The sequences of each configuration the database holds for ``spec``'s settings, over
    the series they all have, and how many series that is."""
    keys = {c: replace(spec, config=c).key() for c in CONFIGS}
    done = {c: store.done(k) & set(range(spec.series)) for c, k in keys.items()}
    present = [c for c in CONFIGS if done[c]]
    common = sorted(set.intersection(*(done[c] for c in present))) if present else []
    return {c: store.sequences(keys[c], common) for c in present}, len(common)


def compare_configs(rows: dict[str, list[dict[str, Any]]], series: int) -> dict[str, Any]:
    """Each configuration's rate and docking quality over its ``rows`` (the same ``series``
    for all); with both, icedock − paper-replica and its Newcombe interval, for docking and
    for docking on the first attempt (where two configurations that both dock every sequence
    still differ), and the paired count of sequences only one of them docked at the first
    attempt."""
    rates = {c: {**_rate(rs), **_quality(rs), "series": series} for c, rs in rows.items()}
    out: dict[str, Any] = {"per_config": rates}
    if len(rows) == 2:
        out["config_difference"] = {
            "between": list(CONFIGS),
            **_difference(*(rates[c] for c in CONFIGS)),
            "first_attempt": _difference(*(rates[c]["first_attempt"] for c in CONFIGS)),
            "first_attempt_paired": _paired_first_attempts(*(rows[c] for c in CONFIGS)),
        }
    return out


def _difference(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """a's rate − b's, with Newcombe's 95 % interval."""
    return {
        "difference": round(a["successes"] / a["n"] - b["successes"] / b["n"], 6),
        "newcombe_95": list(newcombe(a["successes"], a["n"], b["successes"], b["n"])),
    }


def _first_try(row: dict[str, Any]) -> bool:
    return row["outcome"] == "success" and row["attempts"] == 1


def _paired_first_attempts(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> dict[str, Any]:
    """The same series seeds fly the same sequences under both configurations, so they pair:
    how many only ``a`` and only ``b`` docked at the first attempt, and the exact McNemar test
    of those discordant pairs (a two-sided binomial test at 1/2)."""
    from scipy.stats import binomtest

    pairs = {(r.get("case"), r["series"], r["index"]): [_first_try(r)] for r in a}
    for r in b:
        pairs[(r.get("case"), r["series"], r["index"])].append(_first_try(r))
    only_a = sum(x and not y for x, y in pairs.values())
    only_b = sum(y and not x for x, y in pairs.values())
    p = binomtest(only_a, only_a + only_b).pvalue if only_a + only_b else 1.0
    return {"only_first": only_a, "only_second": only_b, "mcnemar_p": float(f"{p:.3g}")}


def _quality(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """How well the sequences docked: on the first attempt (with its interval), the docking
    time and the largest estimate error of a sequence."""
    first = sum(_first_try(r) for r in rows)
    times = [r["docking_time_s"] for r in rows if r["docking_time_s"] is not None]
    errors = [r["max_error_m"] for r in rows if r["max_error_m"] is not None]
    return {
        "first_attempt": {
            "n": len(rows),
            "successes": first,
            "wilson_95": list(wilson(first, len(rows))),
        },
        "docking_time_s": _stats(times, mean=np.mean, p95=_p95, max=np.max),
        "max_error_m": _stats(errors, median=np.median, p95=_p95, max=np.max),
    }


def _p95(values: list[float]) -> float:
    return float(np.percentile(values, 95))


def _stats(values: list[float], **stats: Callable[[list[float]], Any]) -> dict[str, float | None]:
    """Each named statistic of ``values``, to the millimetre or millisecond; None if empty."""
    return {k: round(float(f(values)), 3) if values else None for k, f in stats.items()}


def _totals(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The rate with its interval, the failure classes and the false claims of ``rows``."""
    return {
        **_rate(rows),
        "failure_classes": {c: sum(r["failure_class"] == c for r in rows) for c in FAILURE_CLASSES},
        "false_claims": sum(r["failure_class"] == "false_claim" for r in rows),
    }


def _rate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    k = sum(r["outcome"] == "success" for r in rows)
    return {
        "n": n,
        "successes": k,
        "success_rate": round(k / n, 6) if n else None,
        "wilson_95": list(wilson(k, n)),
    }


def report(
    spec: CampaignSpec, rows: list[dict[str, Any]], configs: dict[str, Any]
) -> dict[str, Any]:
    """report.json's content: totals with the Wilson interval, failure classes, per waypoint
    and depth, per configuration (``configs``: :func:`config_comparison`), every sequence."""
    by_place: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_place.setdefault(f"{r['waypoint']}@{r['depth']:g}m", []).append(r)
    times = [r["docking_time_s"] for r in rows if r["docking_time_s"] is not None]
    return {
        "protocol": spec.protocol,
        "config": spec.config,
        "camera": spec.camera,
        "seed": spec.seed,
        "series": spec.series,
        "code_version": code_version(),
        **_totals(rows),
        "per_waypoint_depth": {place: _rate(rs) for place, rs in by_place.items()},
        **configs,
        "docking_time_s": _stats(times, mean=np.mean, max=np.max),
        # the paper flew its protocols without injected faults: nothing to set a faulted case by
        "paper": PAPER.get(spec.protocol) if spec.faults is None else None,
        "sequences": rows,
    }


def write_faults_report(
    base: CampaignSpec, cases: dict[str, tuple[CampaignSpec, str]], store: Store, out: Path
) -> dict[str, Any]:
    """The faults protocol's reports: each case's own (``cases``: name → its campaign and its
    faults as YAML) in OUT/faults/NAME/, then report.json, report.md and the plots over every
    case, with the fields of any campaign's report and ``per_fault`` (each case's report without
    its sequences, which are listed once, tagged with their case)."""
    parts: dict[str, dict[str, Any]] = {}
    by_config: dict[str, list[dict[str, Any]]] = {}
    tracks: dict[int, list] = {}
    series = 0
    for name, (spec, faults_yaml) in cases.items():
        folder = out / "faults" / name
        folder.mkdir(parents=True, exist_ok=True)
        parts[name] = dict(write_report(spec, store, spec.key(), folder), faults=faults_yaml)
        of_configs, common = config_rows(spec, store)
        for c, rs in of_configs.items():
            by_config.setdefault(c, []).extend(dict(r, case=name) for r in rs)
        series += common
        for track in store.tracks(spec.key(), range(spec.series)).values():
            tracks[len(tracks)] = track  # numbered across the cases, in their order
    rows = [dict(s, case=name) for name, rep in parts.items() for s in rep["sequences"]]
    # the cases fly the paper's protocol under their faults; the whole is the faults protocol
    total = replace(base, protocol="faults", series=sum(s.series for s, _ in cases.values()))
    rep = report(total, rows, compare_configs(by_config, series))
    rep["per_fault"] = {
        name: {k: v for k, v in part.items() if k != "sequences"} for name, part in parts.items()
    }
    rep["sequences"] = rep.pop("sequences")  # last, as in every report
    (out / "report.json").write_text(jsonout.dumps(rep, indent=1) + "\n", encoding="utf-8")
    (out / "report.md").write_text(faults_markdown(rep), encoding="utf-8")
    from icedock.app.campaign_plots import plot_all

    plot_all(rep, tracks, out)
    return rep


def markdown(rep: dict[str, Any]) -> str:
    """report.md: the totals beside the paper's, the failure classes, the per-place table."""
    paper = rep["paper"]
    lines = [
        f"# Campaign: protocol `{rep['protocol']}`, configuration `{rep['config']}`",
        "",
        f"Camera {rep['camera']}, seed {rep['seed']}, {rep['series']} series, icedock "
        f"{rep['code_version']}. Success is judged by the simulator (`docked.truth`) and must "
        "agree with the tree's claim.",
        "",
        "| | sequences | docked | rate | Wilson 95 % |",
        "| --- | --- | --- | --- | --- |",
        f"| {rep['config']} | {rep['n']} | {rep['successes']} "
        f"| {100 * (rep['success_rate'] or 0):.1f} % | {_interval(rep)} |",
    ]
    if paper:
        lines.append(
            f"| the paper (sec. V) | {paper['n']} | {paper['successes']} | "
            f"{100 * paper['successes'] / paper['n']:.1f} % "
            f"| {_interval({'wilson_95': wilson(paper['successes'], paper['n'])})} |"
        )
    lines += [
        "",
        "| configuration (series all have) | sequences | docked | Wilson 95 % | docked at the "
        "first attempt | Wilson 95 % | docking time mean / p95 / max (s) | largest estimate "
        "error median / p95 / max (m) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in rep["per_config"].items():
        first = r["first_attempt"]
        lines.append(
            f"| {name} ({r['series']}) | {r['n']} | {r['successes']} | {_interval(r)} "
            f"| {first['successes']} | {_interval(first)} "
            f"| {_figures(r['docking_time_s'], 1)} | {_figures(r['max_error_m'], 3)} |"
        )
    if "config_difference" in rep:
        diff = rep["config_difference"]
        a, b = diff["between"]
        paired = diff["first_attempt_paired"]
        lines += [
            "",
            f"{a} − {b}: {_points(diff)}; docked at the first attempt, "
            f"{_points(diff['first_attempt'])}. Paired by series seed, {paired['only_first']} "
            f"sequences docked at the first attempt only with {a}, {paired['only_second']} only "
            f"with {b} (exact McNemar p = {paired['mcnemar_p']:.3g}).",
        ]
    lines += ["", "| failure class | sequences |", "| --- | --- |"]
    lines += [f"| {c} | {n} |" for c, n in rep["failure_classes"].items()]
    lines += ["", "| waypoint @ depth | sequences | docked | rate |", "| --- | --- | --- | --- |"]
    for place, r in rep["per_waypoint_depth"].items():
        lines.append(
            f"| {place} | {r['n']} | {r['successes']} | {100 * (r['success_rate'] or 0):.1f} % |"
        )
    return "\n".join(lines) + "\n"


def _interval(rate: dict[str, Any]) -> str:
    lo, hi = rate["wilson_95"]
    return f"{100 * lo:.1f}–{100 * hi:.1f} %"


def _points(diff: dict[str, Any]) -> str:
    lo, hi = diff["newcombe_95"]
    return (
        f"{100 * diff['difference']:+.1f} points, Newcombe 95 % {100 * lo:+.1f} to {100 * hi:+.1f}"
    )


def _figures(stats: dict[str, float | None], digits: int) -> str:
    """``a / b / c`` of a :func:`_stats` result."""
    return " / ".join("–" if v is None else f"{v:.{digits}f}" for v in stats.values())


def faults_markdown(rep: dict[str, Any]) -> str:
    """report.md of the faults protocol: the tables of any campaign over every case (the paper
    has no fault figures), then one row per case, its faults and failure classes."""
    lines = [
        markdown(rep),
        f"{rep['false_claims']} false claims.",
        "",
        "| case | faults | sequences | docked | failure classes |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, r in rep["per_fault"].items():
        classes = ", ".join(f"{c} {n}" for c, n in r["failure_classes"].items() if n) or "none"
        faults = " ".join(r["faults"].split())
        lines.append(f"| {name} | `{faults}` | {r['n']} | {r['successes']} | {classes} |")
    return "\n".join(lines) + "\n"


def write_report(spec: CampaignSpec, store: Store, key: str, out: Path) -> dict[str, Any]:
    """report.json, report.md and the plots of the campaign's series, from the database."""
    series = range(spec.series)
    rep = report(spec, store.sequences(key, series), config_comparison(spec, store))
    (out / "report.json").write_text(jsonout.dumps(rep, indent=1) + "\n", encoding="utf-8")
    (out / "report.md").write_text(markdown(rep), encoding="utf-8")
    from icedock.app.campaign_plots import plot_all

    plot_all(rep, store.tracks(key, series), out)
    return rep


def worker_environment() -> dict[str, str]:
    """The variables a worker starts with: one BLAS and one llvmpipe thread each, so K workers
    use K cores and no more."""
    return {
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "LP_NUM_THREADS": "1",
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }
