"""The runtime: a mission file drives the simulated AUV, which knows only what its sensors say.

One :class:`Run` is a pure function of (mission, scenario, faults, seed).  Its loop runs on
simulation time, at several rates:

    physics   500 Hz   MuJoCo step with the truth hydrodynamics, world-side faults
    sensors   own rates  IMU 100 Hz, DVL 5 Hz, pressure 50 Hz, USBL ~1 Hz, camera 10 Hz
    estimator  with the controller: everything that has *arrived* is fused
    control   50 Hz    guidance reference → PID with feedback linearization (on the estimate)
    tree      10 Hz    the executive ticks; its clock is the simulation clock

Truth flows only into the sensors and into evaluation (errors, recording); the vehicle's side
— localization, guidance, controller, tree — sees samples, the nominal parameters and the
calibration it is told.  Random streams are split from the seed by name, so changing one
component's draws leaves the others' alone.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import signal
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np
from icedock import __version__
from icedock.app.mission_scenario import load_run_scenario, scenario_name
from icedock.app.params import mission_label
from icedock.app.parts import (
    Evaluation,
    Received,
    StartInSolid,
    StartPrior,
    Told,
    VehicleSoftware,
    World,
)
from icedock.behaviors.docking import HISTORY as DOCKING_HISTORY
from icedock.behaviors.docking import PLAN as DOCKING_PLAN
from icedock.behaviors.node import BtNode, Status
from icedock.config import Diagnostic, InputError, Ranged
from icedock.contracts import PoseEstimate, Sample, UsblSample
from icedock.estimation.config import LocalizationConfig, load_file
from icedock.estimation.service import LocalizationService
from icedock.missions import load as load_mission
from icedock.missions.model import Mission
from icedock.sim.camera import RendererUnavailable
from icedock.sim.faults import FaultSchedule, FaultTargets, load_faults
from icedock.sim.scenario import scenario_file, start_source
from icedock.sim.simulator import SimulationUnstable
from icedock.vehicle.control import ControlConfig
from icedock.vehicle.params import Mismatch, load_params

Outcome = Literal["success", "failure", "timeout", "error", "interrupted"]
# how the loop ended, as the recording's last log line says it (the summary's outcome also
# weighs a docking claim against the simulator)
ENDED: dict[Outcome | None, tuple[str, str]] = {
    "success": ("the tree succeeded", "INFO"),
    "failure": ("the tree failed", "WARN"),
    "timeout": ("the time limit (--max-sim-time) was reached", "WARN"),
    "error": ("a node raised (the summary's errors)", "ERROR"),
    "interrupted": ("interrupted", "WARN"),
    None: ("an internal error stopped it", "ERROR"),
}
FALSE_CLAIM = "the tree claimed docked, the simulator saw no dock"
REFUTED = (f"{FALSE_CLAIM} (a false claim: the run fails)", "ERROR")
# the summary's layout; raised when a field changes meaning or goes (docs/run.md lists them)
SUMMARY_SCHEMA_VERSION = 3
# events of one kind listed, as a fault can make thousands: per (sensor, reason) of the
# estimator's rejections, and of the nodes' faults; all are counted (sensors, errors)
LISTED_EVENTS = 20


@dataclass(frozen=True)
class RecordingOptions(Ranged):
    """Where a run's recording goes and how much image data it carries (recording.py writes
    it; kept here so that a run without a recording never imports Rerun)."""

    path: Path | None = None  # an .rrd file
    connect: str | None = None  # stream live to a viewer or server listening here (gRPC URL)
    images: bool = True  # camera images in rendered mode
    image_quality: int = field(default=75, metadata={"min": 1, "max": 100})  # JPEG quality
    image_rate_hz: float = field(
        default=5.0, metadata={"min": 0.01, "unit": "Hz"}
    )  # at most the camera rate

    @property
    def enabled(self) -> bool:
        """Whether anything is recorded: a file, a live viewer, or both."""
        return self.path is not None or self.connect is not None


@dataclass(frozen=True)
class RunOptions(Ranged):
    """The inputs of one run (mission, scenario, faults, seed, limits, tuning); ``icedock run``
    fills them from its options."""

    mission: Path
    scenario: str | None = None  # None: the mission's own 'scenario:', else "basin"
    seed: int = field(default=0, metadata={"min": 0})
    faults: Path | None = None
    camera: Literal["render", "geometric"] = "geometric"
    record: Path | None = None  # shorthand for recording=RecordingOptions(path=record)
    recording: RecordingOptions | None = None
    log: Path | None = None  # an MCAP sensor log (sensor_log.py) for icedock replay
    # s: an hour (the under-ice survey docks at 1958 s)
    max_sim_time: float = field(default=3600.0, metadata={"min": 1e-3, "unit": "s"})
    # the tree's; the control rate over it must be a whole number
    tick_hz: float = field(default=10.0, metadata={"min": 1e-3, "unit": "Hz"})
    control: ControlConfig = field(default_factory=ControlConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    localization_file: Path | None = None  # a file read instead of ``localization``
    mismatch: Mismatch = field(default_factory=Mismatch)
    start_prior: StartPrior = field(default_factory=StartPrior)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.camera not in ("render", "geometric"):
            raise ValueError(f"camera: 'render' or 'geometric', not {self.camera!r}")


def controls_per_tick(opts: RunOptions) -> int:
    """How many control steps the tree's tick period is: the tree ticks on a control step, so
    its rate must divide the control rate (bad input, named as ``--tick-hz``, otherwise)."""
    ratio = opts.control.rate_hz / opts.tick_hz
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
        rates = ", ".join(f"{opts.control.rate_hz / n:g}" for n in (1, 2, 5, 10, 25, 50))
        message = (
            f"{opts.tick_hz:g} Hz: the tree ticks every n-th step of the {opts.control.rate_hz:g}"
            f" Hz control loop, so its rate is {opts.control.rate_hz:g} Hz over a whole number"
            f" ({rates}, ... Hz)"
        )
        raise InputError([Diagnostic("--tick-hz", 0, 0, message)])
    return round(ratio)


class RejectionEvents:
    """The samples the estimator refused, as summary events ``{t (their time of validity),
    sensor, rejected}``: each (sensor, reason) up to LISTED_EVENTS times, as a fault can
    make thousands (all are counted in the summary's ``sensors``); those of the rest in the
    dock, refused as ``uninitialized``, are counted only.  It holds nothing but its events: the
    service it listens to is the vehicle's, which must not reach the run or the simulator."""

    def __init__(self) -> None:
        self.events: list[dict[str, Any]] = []
        self._listed: Counter[tuple[str, str]] = Counter()

    def listen(self, service: LocalizationService) -> None:
        service.rejection_listeners.append(self.rejected)
        service.listeners.append(
            lambda e: None if e.accepted else self.rejected(e.sensor, e.reason, e.t_valid)
        )

    def rejected(self, sensor: str, reason: str, t_valid: float) -> None:
        if reason == "uninitialized":
            return
        self._listed[sensor, reason] += 1
        if self._listed[sensor, reason] <= LISTED_EVENTS:
            self.events.append({"t": round(t_valid, 3), "sensor": sensor, "rejected": reason})


class Run:
    """One run composed of its named parts (:mod:`icedock.app.parts`): the world, what the
    vehicle is told, the vehicle's software, the evaluation and, optionally, the recording.
    :meth:`execute` flies it and returns the summary dict."""

    def __init__(self, opts: RunOptions):
        self.opts = opts
        self.controls_per_tick = controls_per_tick(opts)
        self.failure: str | None = None  # why the simulator stopped the run, if it did
        self.mission = load_mission(opts.mission)
        self.scenario = load_run_scenario(self.mission, opts.scenario)
        self.nominal = load_params()
        targets = FaultTargets.of(self.scenario, self.nominal)
        self.fault_list = load_faults(opts.faults, targets) if opts.faults else ()
        self.schedule = FaultSchedule(self.fault_list, opts.seed)
        try:
            self.world = World(
                self.scenario, self.schedule, self.nominal, opts.mismatch, opts.camera, opts.seed
            )
        except StartInSolid as exc:
            name = scenario_name(self.mission, opts.scenario)
            raise InputError([Diagnostic(*start_source(name), f"Scenario: start: {exc}")]) from None
        except RendererUnavailable as exc:  # the environment the user gave, named, not a bug
            raise InputError([Diagnostic("--camera render", 0, 0, str(exc))]) from None
        self.told = Told.of(self.world, self.nominal, opts.start_prior)
        self.vehicle = VehicleSoftware(
            self.mission,
            self.told,
            self.nominal,
            localization_config(opts),
            opts.control,
        )
        self.evaluation = Evaluation.from_start(self.told.rest_s)
        self.received = Received()
        self.events: list[dict[str, Any]] = []
        self._errors_seen = 0  # entries of the executive's faults already in the events
        self.rejections = RejectionEvents()
        self.rejections.listen(self.vehicle.loc)
        self._reported: dict[str, Status] = {}  # node path → the last status reported
        self._last_result: dict[str, Status] = {}  # node path → the last status returned (not IDLE)
        self.wall_breakdown = dict.fromkeys(
            ("physics", "sensors", "estimator", "control", "tree", "evaluation_and_recording"), 0.0
        )
        self._u = np.zeros(len(self.world.sim.hydro.actuators))
        self.log = None
        self.output_errors: list[str] = []  # a log or recording that could not be written
        if opts.log is not None:
            from icedock.app.sensor_log import SensorLog

            run = {
                "mission": mission_label(opts.mission),
                "scenario": self._scenario_name(),
                "seed": opts.seed,
                "camera": opts.camera,
                "faults_file": _text(opts.faults),
                "localization_file": _text(opts.localization_file),
                "calibration": self.world.calibration_record(),
            }
            log = SensorLog(opts.log, self.vehicle.setup, run, list(self.fault_list))
            self.log = WrittenOutput(log, f"--log {opts.log}", self.output_errors)
        recording = opts.recording or RecordingOptions(path=opts.record)
        self.recorder = None
        if recording.enabled:
            from icedock.app.recording import attach_recorder  # Rerun only when recording

            where = f"--record {recording.path}" if recording.path else "the recording"
            try:
                recorder = attach_recorder(recording, self)
            except RuntimeError as exc:  # Rerun's I/O error, at the first write (a full disk)
                if not _write_failed(exc):
                    raise
                raise InputError([Diagnostic(where, 0, 0, f"cannot write: {exc}")]) from None
            self.recorder = WrittenOutput(recorder, where, self.output_errors)

    # ------------------------------------------------------------------ loop
    def execute(
        self, progress: Callable[[float, float, str], None] | None = None
    ) -> dict[str, Any]:
        """Fly the mission until the tree finishes, the time runs out or Ctrl-C; the summary.

        The schedule: physics at 500 Hz with the sensors polled after each step; at 50 Hz the
        vehicle fuses what has arrived and commands the thrusters, and the evaluation compares
        truth and estimate; at ``tick_hz`` (10 Hz unless set) the tree ticks (and the recording
        is written).  A run that
        starts in the dock first rests there, pressed on the end stop, while the INS aligns
        (:class:`~icedock.app.parts.StartPrior`); the tree's first tick follows the rest.
        """
        opts, world, vehicle = self.opts, self.world, self.vehicle
        sim = world.sim
        substeps_control = round(1.0 / (opts.control.rate_hz * sim.dt))
        controls_per_tick = self.controls_per_tick
        wall0 = time.perf_counter()
        status, k, rest_steps = Status.RUNNING, 0, 0
        outcome: Outcome | None = None
        clock = time.perf_counter
        spent = self.wall_breakdown
        self._catch_interrupts()
        try:
            while outcome is None:
                t_before = sim.time
                for _ in range(substeps_control):
                    t0 = clock()
                    world.step()
                    t1 = clock()
                    for sample in world.sensors.poll(sim):
                        self._deliver(sample)
                    spent["physics"] += t1 - t0
                    spent["sensors"] += clock() - t1
                try:
                    sim.check_stable()
                except SimulationUnstable as exc:
                    self.failure = f"after {t_before:.2f} s simulated: {exc}"
                    outcome = "error"
                    break
                t0 = clock()
                est = vehicle.estimate(sim.time)
                if est is None:  # resting in the dock, pressed on the stop, as the INS aligns
                    self._u = world.command(vehicle.rest_command())
                    spent["estimator"] += clock() - t0
                    outcome = self._outcome(status)
                    rest_steps += 1
                    if self.recorder is not None and rest_steps % controls_per_tick == 0:
                        self._record_step(sim.truth(), None)  # the world, without an estimate
                    continue
                t1 = clock()
                self._u = world.command(vehicle.control(est))
                t2 = clock()
                k += 1
                tick = k % controls_per_tick == 0
                truth = sim.truth()
                if self.log is not None:
                    self.log.step(sim.time, est, truth)
                self.evaluation.sample(sim.time, truth, est)
                world.judge.sample(truth)
                if tick and self.recorder is not None:
                    self._record_step(truth, est)
                t3 = clock()
                spent["estimator"] += t1 - t0
                spent["control"] += t2 - t1
                spent["evaluation_and_recording"] += t3 - t2
                if tick:
                    status = vehicle.tick(sim.time)
                    self._log_status_changes()
                    self._log_errors()
                    self._observe_docking()
                    self._record_tick()
                    spent["tree"] += clock() - t3
                    if progress is not None:
                        progress(sim.time, clock() - wall0, self._running_leaf())
                outcome = self._outcome(status)
        finally:
            try:
                world.close()
                if self.recorder is not None:
                    why, level = REFUTED if self._refuted(outcome) else ENDED[outcome]
                    if self.failure is not None:
                        why = self.failure
                    self.recorder.log(sim.time, f"run ended at {sim.time:.1f} s: {why}", level)
                    self.recorder.close()
                if self.log is not None:
                    self.log.close()
            finally:
                self._restore_handlers()  # after the outputs are closed: see _catch_interrupts
        return self._summary(outcome, status, time.perf_counter() - wall0)

    def _refuted(self, outcome: Outcome | None) -> bool:
        """Whether the tree succeeded, or ran out of time, after a docking claim the simulator
        does not confirm: the run then fails (a fault's ``error`` and Ctrl-C stand)."""
        return outcome in ("success", "timeout") and self.world.judge.false_claim()

    def _outcome(self, status: Status) -> Outcome | None:
        """How the run ends after this control step (None: it goes on): the tree's result, else
        the time limit, else Ctrl-C.  A node's fault during the run makes a finished tree's
        result and a timeout an ``error``: the tree went on in a safe branch, its result is
        not the mission's."""
        sim = self.world.sim
        if status is not Status.RUNNING:
            outcome: Outcome = "failure" if status is not Status.SUCCESS else "success"
        # MuJoCo sums its steps in float: 2.9 s is 2.8999… s, and a step more would overshoot
        elif sim.time >= self.opts.max_sim_time - 0.5 * sim.dt:
            outcome = "timeout"
        else:
            return "interrupted" if self._interrupted else None
        return "error" if self.vehicle.executive.faults else outcome

    def _catch_interrupts(self) -> None:
        """Ctrl-C ends the run at the next control step with outcome ``interrupted`` (summary
        written, recording closed) instead of raising inside MuJoCo, Rerun or numpy; so does
        SIGTERM where the program treats it as an interrupt (the ``icedock`` command does; a
        campaign's worker keeps the default, so that stopping the pool stops it).  Signals
        after the first change nothing until the recording and the log are closed: the run
        ends within a control step, and a second Ctrl-C raised in its shutdown had lost the
        summary (an audit pressed it twice within milliseconds)."""
        self._interrupted = False
        self._previous_handlers: dict[int, Any] = {}
        if threading.current_thread() is not threading.main_thread():
            return

        def interrupted(signum, frame):
            self._interrupted = True

        for sig in (signal.SIGINT, signal.SIGTERM):
            if callable(signal.getsignal(sig)):
                self._previous_handlers[sig] = signal.signal(sig, interrupted)

    def _restore_handlers(self) -> None:
        for sig, handler in self._previous_handlers.items():
            signal.signal(sig, handler)

    def _deliver(self, sample: Sample) -> None:
        """A sample at its arrival to the vehicle (a USBL fix to the recording too)."""
        self.received.count(sample)
        if self.log is not None:
            self.log.sample(sample)
        if isinstance(sample, UsblSample) and self.recorder is not None:
            # drawn at the estimated depth; at rest, before there is one, at the told start's
            loc = self.vehicle.loc
            where = loc.estimate().position if loc.initialized else self.told.start_position
            self.recorder.usbl(sample, float(where[2]))
        self.vehicle.receive(sample)

    def _observe_docking(self) -> None:
        """After a tick: the docking-stage changes to the judge and the recording."""
        board = self.vehicle.executive.scope
        if DOCKING_HISTORY not in board:
            return
        history = board.get(DOCKING_HISTORY)
        if self.recorder is not None:
            previous = history[self.world.judge.seen - 1][1] if self.world.judge.seen else None
            for t, state, error in history[self.world.judge.seen :]:
                self.recorder.docking_stage(t, state, error, previous)
                previous = state
        self.world.judge.observe(history)

    def _scenario_name(self) -> str:
        return scenario_name(self.mission, self.opts.scenario)

    def _record_step(self, truth: Any, est: PoseEstimate | None) -> None:
        """The tick's poses, errors, thrusters and depth into the recording."""
        assert self.recorder is not None
        ev, loc = self.evaluation, self.vehicle.loc
        self.recorder.step(
            self.world.sim.time,
            truth,
            est,
            thrusters=self._u,
            switch_force=self.world.sim.switch_force(),
            pressure_offset=loc.pressure_offset() if loc.initialized else (0.0, 0.0),
            held_correction=loc.held_correction(),
            position_error=ev.position_error.final,
            heading_error_deg=ev.heading_error.final,
        )

    def _reanchoring_events(self) -> list[dict[str, Any]]:
        """Each re-anchoring from tags with the frame that justified it (its NIS against its
        dof); ``localization.reanchorings[k - 1]`` has the rest."""
        return [
            {"t": round(r.t, 3), "reanchoring": k, "nis": round(r.nis, 2), "dof": r.dof}
            for k, r in enumerate(self.vehicle.loc.reanchorings, start=1)
        ]

    def _log_errors(self) -> None:
        """The tick's faults (a leaf that raised, a script error) into the events, the first
        LISTED_EVENTS of them (a retried leaf can raise at every tick; ``errors`` has all)."""
        faults = self.vehicle.executive.faults
        for fault in faults[self._errors_seen : LISTED_EVENTS]:
            self.events.append({"t": round(self.world.sim.time, 3), "error": str(fault)})
        self._errors_seen = len(faults)

    def _log_status_changes(self) -> None:
        """The tick's status changes, in order, into the events and the recording.  A node a
        reactive parent resets to IDLE each tick and that returns the same status again is not
        news."""
        changed = False
        for node, status in self.vehicle.status_changes:
            if self._reported.get(node.args.path) is status:
                continue
            self._reported[node.args.path] = status
            if status is not Status.IDLE:
                self._last_result[node.args.path] = status
            self.events.append(
                {"t": round(self.world.sim.time, 3), "node": node.args.path, "status": status.value}
            )
            if self.recorder is not None:
                self.recorder.log(
                    self.world.sim.time,
                    f"{node.args.path}: {status.value}",
                    level="WARN" if status is Status.FAILURE else "INFO",
                )
                changed = True
        if changed and self.recorder is not None:  # changed: something was recorded
            self.recorder.tree(self.world.sim.time, self.vehicle.executive.root, self._last_result)
        self.vehicle.status_changes.clear()

    def _record_tick(self) -> None:
        """The tree's side of a tick in the recording: scores, thresholds, waypoint, docking
        plan."""
        if self.recorder is None:
            return
        board = self.vehicle.executive.scope
        plan = board.get(DOCKING_PLAN) if DOCKING_PLAN in board else None
        self.recorder.tree_step(
            self.world.sim.time,
            self.vehicle.guidance.active,
            plan,
            self.vehicle.loc.estimate().position,
        )

    def _running_leaf(self) -> str:
        running = [
            n
            for n in self.vehicle.executive.root.iterate()
            # py_trees types iterate() for its base class; the executive builds only BtNodes
            if isinstance(n, BtNode) and n.result is Status.RUNNING and not n.children
        ]
        return running[-1].name if running else ""

    def _breakdown(self) -> dict[str, float]:
        """The loop's wall time by part, s: the camera's rendering and detection taken out of
        the sensors'."""
        spent = dict(self.wall_breakdown)
        camera = self.world.sensors.wall_s()
        spent["sensors"] -= sum(camera.values())
        parts = {
            "physics": spent.pop("physics"),
            "rendering": camera.get("rendering", 0.0),
            "detection": camera.get("detection", 0.0),
            **spent,
        }
        return {k: round(v, 3) for k, v in parts.items()}

    def _summary(self, outcome: Outcome, status: Status, wall: float) -> dict[str, Any]:
        docked = self.world.judge.finish(self.world.sim.time)
        if self._refuted(outcome):
            outcome = "failure"
        health = self.vehicle.loc.health()
        sensors = self.world.sensors.counters()
        for name in {*sensors, *health.accepted, *health.rejected}:  # every field, 0 or {} too
            counts = sensors.setdefault(name, {})
            counts["fused_by_estimator"] = health.accepted.get(name, 0)
            counts["rejected"] = dict(health.rejected.get(name, {}))
        self.received.add_to(sensors)
        blackboard = {
            k: v
            for k, v in self.vehicle.executive.blackboard().items()
            if isinstance(v, (bool, int, float, str))
        }
        opts = self.opts
        errors = [str(d) for d in self.vehicle.executive.faults]
        errors += [self.failure] if self.failure is not None else []  # the simulator's, last
        return {
            "schema_version": SUMMARY_SCHEMA_VERSION,
            "icedock_version": __version__,
            "mission": mission_label(opts.mission),
            "scenario": self._scenario_name(),
            "camera": opts.camera,
            "faults_file": _text(opts.faults),
            "localization_file": _text(opts.localization_file),
            "max_sim_time_s": opts.max_sim_time,
            "tick_hz": opts.tick_hz,
            "outcome": outcome,
            "tree_status": status.value,
            "last_error": errors[-1] if errors else None,
            "errors": errors,
            "seed": self.opts.seed,
            "sim_time_s": round(self.world.sim.time, 6),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(self.world.sim.time / wall, 2) if wall > 0 else None,
            "wall_time_breakdown_s": self._breakdown(),
            "blackboard": blackboard,
            "localization": {
                "position_error_m": self.evaluation.position_error.as_dict(),
                "heading_error_deg": self.evaluation.heading_error.as_dict(),
                "reinitializations": health.reinitializations,
                "reanchorings": [
                    {
                        k: round(v, 4) if isinstance(v, float) else v
                        for k, v in dataclasses.asdict(r).items()
                    }
                    for r in self.vehicle.loc.reanchorings
                ],
                "covariance_repairs": health.covariance_repairs,
            },
            "sensors": sensors,
            "faults": [dataclasses.asdict(f) for f in self.schedule.faults],
            "events": sorted(
                self.events
                + self.world.judge.events
                + self.rejections.events
                + self._reanchoring_events(),
                key=lambda e: e["t"],
            ),
            "docked": docked,
            "attempts": [a.as_dict() for a in self.world.judge.attempts],
            "output_errors": self.output_errors,
        }


def _write_failed(exc: Exception) -> bool:
    """Whether ``exc`` is a failed write: an OSError, or Rerun's RuntimeError "... (os error
    28)" (any other RuntimeError is a bug, not the disk)."""
    return isinstance(exc, OSError) or "os error" in str(exc)


class WrittenOutput:
    """A recorder or sensor log whose writes can fail with the disk (full, gone): the first
    failure is noted in ``errors`` and the output stops, and the run goes on to its summary
    rather than ending in a traceback that loses it."""

    def __init__(self, output: Any, where: str, errors: list[str]):
        self._output, self._where, self._errors = output, where, errors
        self._failed = False

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._output, name)
        if not callable(value):
            return value

        def written(*args: Any, **kwargs: Any) -> Any:
            if self._failed:
                return None
            try:
                return value(*args, **kwargs)
            except (OSError, RuntimeError) as exc:
                if not _write_failed(exc):
                    raise
                self._failed = True
                reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
                self._errors.append(f"{self._where}: cannot write: {reason}")
                return None

        return written


def localization_config(opts: RunOptions) -> LocalizationConfig:
    """The estimator's configuration: the ``--localization`` file's, else the options'."""
    return load_file(opts.localization_file) if opts.localization_file else opts.localization


def _text(path: Path | None) -> str | None:
    """A file option as the summary and the log name it (null: not given)."""
    return None if path is None else str(path)


def files_read(opts: RunOptions, mission: Mission | None = None) -> list[tuple[str, Path]]:
    """Every file a run of ``opts`` reads, resolved, with what it is to the run: the mission
    and its includes, the scenario (named by ``--scenario`` or by the mission), faults and the
    localization file.  ``mission``: the mission already loaded (else it is loaded here); one
    that does not load gives only itself (the run refuses it)."""
    read = [("MISSION", opts.mission.resolve())]
    if mission is None:
        with contextlib.suppress(InputError):
            mission = load_mission(opts.mission)
    if mission is not None:
        read += [("the mission's include", p) for p in mission.files if p != read[0][1]]
        read.append(("scenario", scenario_file(scenario_name(mission, opts.scenario)).resolve()))
    elif opts.scenario is not None:
        read.append(("--scenario", scenario_file(opts.scenario).resolve()))
    given = {"--faults": opts.faults, "--localization": opts.localization_file}
    return read + [(name, path.resolve()) for name, path in given.items() if path is not None]


def run_id(opts: RunOptions, mission: Mission) -> str:
    """The run's name for Rerun (its recording id): the mission, the seed and a digest of every
    input (the files' contents, the options).  Another run gets another id: one id for two runs
    (a nominal and a faulted one of a mission and seed) merges them in a viewer holding both."""
    digest = hashlib.sha256(
        repr(dataclasses.replace(opts, record=None, recording=None, log=None)).encode()
    )
    for _, path in files_read(opts, mission):
        digest.update(path.read_bytes() if path.is_file() else b"")
    return f"{opts.mission.stem}-seed{opts.seed}-{digest.hexdigest()[:8]}"


def check(opts: RunOptions) -> list[Diagnostic]:
    """Every problem of the mission, the scenario and the fault file together (each file is
    read even when another fails), then — if they all load — of building the run from them
    (node services, the executive).  Empty: the run would start."""
    problems: list[Diagnostic] = []
    mission = None
    try:
        mission = load_mission(opts.mission)
    except InputError as exc:
        problems += exc.diagnostics
    scenario = None
    try:
        loaded = load_run_scenario(mission, opts.scenario)
        if mission is not None or opts.scenario is not None:  # else not the run's scenario
            scenario = loaded
    except InputError as exc:
        problems += exc.diagnostics
    try:
        if opts.faults:  # without the run's scenario, the tags a fault names go unchecked
            load_faults(opts.faults, FaultTargets.of(scenario, load_params()))
    except InputError as exc:
        problems += exc.diagnostics
    try:
        localization_config(opts)
    except InputError as exc:
        problems += exc.diagnostics
    if not problems:
        try:  # built without its outputs: a dry run leaves an earlier log or recording alone
            Run(dataclasses.replace(opts, log=None, record=None, recording=None)).world.close()
        except InputError as exc:
            problems += exc.diagnostics
    return problems


def run(opts: RunOptions, progress=None) -> dict[str, Any]:
    """Load, build and execute one run (bad input raises :class:`icedock.config.InputError`)."""
    return Run(opts).execute(progress)
