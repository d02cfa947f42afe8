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

import dataclasses
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from icedock.app.recording import RecordingOptions
from icedock.behaviors.clock import ManualClock
from icedock.behaviors.docking import HISTORY as DOCKING_HISTORY
from icedock.behaviors.docking import PLAN as DOCKING_PLAN
from icedock.behaviors.node import BtNode, Status
from icedock.contracts import (
    CameraModel,
    CameraSample,
    DockContactSample,
    DockPose,
    PoseEstimate,
    UsblSample,
    VehicleGeometry,
    euler_to_matrix,
    matrix_to_euler,
    wrap_angle,
)
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.service import LocalizationService
from icedock.missions import load as load_mission
from icedock.missions.executive import Executive
from icedock.streams import stream
from icedock.vehicle.control import ControlConfig, Controller
from icedock.vehicle.feeds import DetectionFeed, DockContactFeed
from icedock.vehicle.guidance import GuidanceService
from icedock.vehicle.model import max_acceleration
from icedock.vehicle.params import Mismatch, draw_truth, load_params

Outcome = Literal["success", "failure", "timeout", "error", "interrupted"]


@dataclass(frozen=True)
class RunOptions:
    mission: Path
    scenario: str | None = None  # None: the mission's own 'scenario:', else "basin"
    seed: int = 0
    faults: Path | None = None
    camera: Literal["render", "geometric"] = "geometric"
    record: Path | None = None  # shorthand for recording=RecordingOptions(path=record)
    recording: RecordingOptions | None = None
    max_sim_time: float = 1800.0  # s
    tick_hz: float = 10.0
    control: ControlConfig = field(default_factory=ControlConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    mismatch: Mismatch = field(default_factory=Mismatch)


def _appender(log: list) -> Any:
    """``on_status`` for the executive: appends (node, status) to ``log``, and reaches nothing
    else."""
    return lambda node, status: log.append((node, status))


@dataclass
class ErrorStats:
    """Running mean / max / final of a non-negative error."""

    total: float = 0.0
    count: int = 0
    max: float = 0.0
    final: float = 0.0

    def add(self, e: float) -> None:
        self.total += e
        self.count += 1
        self.max = max(self.max, e)
        self.final = e

    def as_dict(self) -> dict[str, float]:
        return {
            "mean": self.total / self.count if self.count else 0.0,
            "max": self.max,
            "final": self.final,
        }


class Run:
    """Build everything for one run; :meth:`execute` flies it and returns the summary dict."""

    def __init__(self, opts: RunOptions):
        from icedock.app.judge import DockingJudge
        from icedock.sim.faults import (
            FaultSchedule,
            WorldFaults,
            faulted_dock_pose,
            faulted_tag_priors,
            load_faults,
        )
        from icedock.sim.scenario import load_scenario, realise
        from icedock.sim.sensor_suite import SensorSuite
        from icedock.sim.simulator import Simulator
        from icedock.sim.world import basin_world

        self.opts = opts
        self.mission = load_mission(opts.mission)
        self.scenario = load_scenario(self._scenario_name())
        faults = load_faults(opts.faults) if opts.faults else ()
        self.schedule = FaultSchedule(faults, opts.seed)
        rho = self.scenario.basin.water_density
        self.nominal = load_params()
        self.body = VehicleGeometry(
            np.array([self.nominal.length / 2.0, 0.0, 0.0]), self.nominal.diameter / 2.0
        )
        self.world = realise(
            self.scenario, stream(opts.seed, "world"), nose_offset=self.body.nose_b[0]
        )
        truth = draw_truth(self.nominal, opts.mismatch, stream(opts.seed, "truth"), rho)
        self.sensors_camera_model = camera = CameraModel()
        # ---- the simulator (truth)
        self.sim = Simulator(
            basin_world(self.world, truth, camera), truth, rho, self.world.current_ned
        )
        self.world_faults = WorldFaults(self.sim, self.schedule)
        dock = self.scenario.dock
        self.sensors = SensorSuite(
            self.sim,
            camera_mode=opts.camera,
            tags=self.world.true_tags,
            usbl_base_position=dock.position,
            water_density=rho,
            atmospheric_pressure=self.scenario.basin.atmospheric_pressure,
            seed=opts.seed,
            faults=self.schedule,
            camera_model=camera,
            dock_switch_threshold=dock.switch_threshold,
        )
        self.judge = DockingJudge(self.sim, dock, self.body.nose_b[0])
        # ---- what the vehicle is told: calibration (maybe faulted), nominal start, nominal params
        self.told_tags = told_tags = faulted_tag_priors(self.world.calibrated_tags, self.schedule)
        surveyed_position, surveyed_yaw = self.world.calibrated_dock
        p_dock, c_dock = faulted_dock_pose(
            surveyed_position, euler_to_matrix(0.0, 0.0, surveyed_yaw), self.schedule
        )
        self.told_dock = DockPose(p_dock, float(np.arctan2(c_dock[1, 0], c_dock[0, 0])))
        self.loc = LocalizationService(
            opts.localization, told_tags, camera, tuple(max_acceleration(self.nominal, rho))
        )
        start = self.scenario.start
        # the vehicle is told its nominal start; one in the dock it places from the told dock pose
        position, yaw = start.pose(self.told_dock if start.docked else dock, self.body.nose_b[0])
        sigma_p = 0.05 if start.docked else max(start.position_jitter_m, 0.05)
        sigma_yaw = np.deg2rad(1.0 if start.docked else max(start.yaw_jitter_deg, 1.0))
        cov = np.diag(
            [sigma_p**2] * 3 + [np.deg2rad(1.0) ** 2] * 2 + [sigma_yaw**2] + [0.01**2] * 3
        )
        self.loc.initialize(0.0, position, euler_to_matrix(0.0, 0.0, yaw), cov)
        # ---- guidance, control, the feeds leaves read, executive
        self.controller = Controller(self.nominal, opts.control)
        self.guidance = GuidanceService(self.loc)
        self.guidance.hold()
        self.detections, self.dock_contact = DetectionFeed(), DockContactFeed()
        self.clock = ManualClock()  # tells the leaves the time, and nothing else of the simulator
        self.events: list[dict[str, Any]] = []
        self._reported: dict[str, Status] = {}
        self._last_result: dict[
            str, Status
        ] = {}  # node path → the last status it returned (not IDLE)
        # the tree appends (node, status) here as it ticks; the runtime reads it after each tick, so
        # nothing the leaves can reach leads back to the runtime (and from there to truth)
        self._status_changes: list[tuple[Any, Status]] = []
        self.executive = Executive(
            self.mission,
            clock=self.clock,
            localization=self.loc,
            guidance=self.guidance,
            dock=self.told_dock,
            detections=self.detections,
            dock_contact=self.dock_contact,
            body=self.body,
            on_status=_appender(self._status_changes),
        )
        self.wall_breakdown = dict.fromkeys(
            ("physics", "sensors", "estimator", "control", "tree", "evaluation_and_recording"), 0.0
        )
        self.position_error, self.heading_error = ErrorStats(), ErrorStats()
        # evaluation listeners, fn(t, truth, estimate) at 50 Hz: tests and tools that need the
        # error's time series (truth stays on this side; nothing here reaches the vehicle)
        self.evaluation_listeners: list = []
        self._u = np.zeros(len(self.sim.hydro.actuators))
        recording = opts.recording or RecordingOptions(path=opts.record)
        self.recorder = self._recorder(recording, faults) if recording.enabled else None

    def _recorder(self, options: RecordingOptions, faults):
        """The recording, with the static scene drawn and its listeners on the sensors and the
        filter."""
        from icedock.app.recording import RunRecorder
        from icedock.behaviors.scores import DockingConditions, Glideslope
        from icedock.sim.scene import static_shapes

        camera = self.sensors.camera
        r = RunRecorder(
            options,
            f"{Path(self.opts.mission).stem}-seed{self.opts.seed}",
            self.sensors_camera_model,
            camera.config.rate_hz if camera is not None else 1.0,
            focus=self.scenario.dock.position,
        )
        sim = self.sim
        r.scene(
            static_shapes(sim.model, sim.data, sim.hydro.body),
            self.world.true_tags,
            self.told_tags,
            self.scenario.dock.position,
            self.nominal.length,
            self.nominal.diameter / 2.0,
        )
        nodes = list(self.executive.root.iterate())
        for node in nodes:
            if isinstance(node, Glideslope):
                cone = {
                    p.name: node.input_or(p.name, p.default)
                    for p in node.PORTS
                    if p.name in ("half_angle_deg", "apex_m", "max_range_m")
                }
                r.glideslope(node.name, self.told_dock, **cone)
        self._conditions = [
            n for n in nodes if isinstance(n, DockingConditions)
        ]  # recorded by tree position
        r.faults(faults)
        r.tree(0.0, self.executive.root, {})
        self.sensors.listeners.append(
            lambda name, sample: (
                r.measured(name, sample, sim, self.sensors) if name in ("dvl", "camera") else None
            )
        )
        self.loc.listeners.append(r.innovation)
        self.loc.rejection_listeners.append(r.rejection)
        return r

    # ------------------------------------------------------------------ loop
    def execute(self, progress=None) -> dict[str, Any]:
        opts = self.opts
        sim = self.sim
        substeps_control = round(1.0 / (opts.control.rate_hz * sim.dt))
        controls_per_tick = round(opts.control.rate_hz / opts.tick_hz)
        wall0 = time.perf_counter()
        status, k = Status.RUNNING, 0
        outcome: Outcome | None = None
        clock = time.perf_counter
        spent = self.wall_breakdown
        self._catch_sigint()
        try:
            while outcome is None:
                for _ in range(substeps_control):
                    t0 = clock()
                    sim.step()
                    self.world_faults.update(sim)
                    t1 = clock()
                    for sample in self.sensors.poll(sim):
                        self._deliver(sample)
                    spent["physics"] += t1 - t0
                    spent["sensors"] += clock() - t1
                t0 = clock()
                self.loc.advance(sim.time)
                est = self.loc.estimate()
                t1 = clock()
                self._control(est)
                t2 = clock()
                k += 1
                self.judge.sample(self._evaluate(est, record=k % controls_per_tick == 0))
                t3 = clock()
                spent["estimator"] += t1 - t0
                spent["control"] += t2 - t1
                spent["evaluation_and_recording"] += t3 - t2
                if k % controls_per_tick == 0:
                    self.clock.set(sim.time)
                    status = self.executive.tick()
                    self._log_status_changes()
                    self._observe_docking()
                    self._record_tick()
                    spent["tree"] += clock() - t3
                    if progress is not None:
                        progress(sim.time, clock() - wall0, self._running_leaf())
                if status is not Status.RUNNING:
                    outcome = (
                        "error"
                        if self.executive.faults
                        else ("success" if status is Status.SUCCESS else "failure")
                    )
                elif sim.time >= opts.max_sim_time:
                    outcome = "timeout"
                elif self._interrupted:
                    outcome = "interrupted"
        finally:
            self._restore_sigint()
            self.sensors.close()
            if self.recorder is not None:
                self.recorder.close()
        return self._summary(outcome, status, time.perf_counter() - wall0)

    def _catch_sigint(self) -> None:
        """Ctrl-C ends the run at the next control step with outcome ``interrupted`` (summary
        written, recording closed) instead of raising inside MuJoCo, Rerun or numpy; a second
        Ctrl-C falls back to Python's default and stops at once."""
        self._interrupted = False
        self._previous_sigint = None
        if threading.current_thread() is not threading.main_thread():
            return

        def interrupted(signum, frame):
            self._interrupted = True
            signal.signal(signal.SIGINT, signal.default_int_handler)

        self._previous_sigint = signal.signal(signal.SIGINT, interrupted)

    def _restore_sigint(self) -> None:
        if self._previous_sigint is not None:
            signal.signal(signal.SIGINT, self._previous_sigint)

    def _deliver(self, sample) -> None:
        """A sample at its arrival: the dock contact to its feed, the rest to localization
        (and camera frames to the detection feed too)."""
        if isinstance(sample, DockContactSample):
            self.dock_contact.push(sample)
            return
        if isinstance(sample, CameraSample):
            self.detections.push(sample)
        elif isinstance(sample, UsblSample) and self.recorder is not None:
            self.recorder.usbl(sample, float(self.loc.estimate().position[2]))
        self.loc.push(sample)

    def _observe_docking(self) -> None:
        """After a tick: the docking-stage changes to the judge and the recording."""
        board = self.executive.scope
        if DOCKING_HISTORY not in board:
            return
        history = board.get(DOCKING_HISTORY)
        if self.recorder is not None:
            previous = history[self.judge.seen - 1][1] if self.judge.seen else None
            for t, state, error in history[self.judge.seen :]:
                self.recorder.docking_stage(t, state, error, previous)
                previous = state
        self.judge.observe(history)

    def _scenario_name(self) -> str:
        """--scenario, else the mission's own (a file named relative to the mission), else basin."""
        if self.opts.scenario is not None:
            return self.opts.scenario
        named = self.mission.scenario
        if named is None:
            return "basin"
        beside = Path(self.mission.file).parent / named
        return str(beside) if beside.suffix in (".yaml", ".yml") and beside.exists() else named

    def _control(self, est: PoseEstimate) -> None:
        ref = self.guidance.reference(est.position, est.c_b_n, self.controller.dt)
        nu = np.concatenate([est.velocity_b, est.angular_rate_b])
        u = self.controller.update(est.position, est.c_b_n, nu, ref)
        self._u = self.world_faults.apply_thruster_faults(u, self.sim.time)
        self.sim.command(self._u)

    def _evaluate(self, est: PoseEstimate, record: bool):
        """Truth − estimate, for the summary and the recording only (never fed back); recorded at
        the tick rate.  Returns the true state it read."""
        truth = self.sim.truth()
        self.position_error.add(float(np.linalg.norm(truth.position - est.position)))
        yaw_t, yaw_e = matrix_to_euler(truth.c_b_n)[2], matrix_to_euler(est.c_b_n)[2]
        self.heading_error.add(float(abs(np.rad2deg(wrap_angle(yaw_t - yaw_e)))))
        for listener in self.evaluation_listeners:
            listener(self.sim.time, truth, est)
        if record and self.recorder is not None:
            self.recorder.step(
                self.sim.time,
                truth,
                est,
                thrusters=self._u,
                switch_force=self.sim.switch_force(),
                pressure_offset=self.loc.pressure_offset(),
                position_error=self.position_error.final,
                heading_error_deg=self.heading_error.final,
            )
        return truth

    def _log_status_changes(self) -> None:
        """The tick's status changes, in order, into the events and the recording.  A node a
        reactive parent resets to IDLE each tick and that returns the same status again is not
        news."""
        changed = False
        for node, status in self._status_changes:
            if self._reported.get(node.args.path) is status:
                continue
            self._reported[node.args.path] = status
            if status is not Status.IDLE:
                self._last_result[node.args.path] = status
            self.events.append(
                {"t": round(self.sim.time, 3), "node": node.args.path, "status": status.value}
            )
            if self.recorder is not None:
                self.recorder.log(
                    self.sim.time,
                    f"{node.args.path}: {status.value}",
                    level="WARN" if status is Status.FAILURE else "INFO",
                )
                changed = True
        if changed and self.recorder is not None:  # changed: something was recorded
            self.recorder.tree(self.sim.time, self.executive.root, self._last_result)
        self._status_changes.clear()

    def _record_tick(self) -> None:
        """The tree's side of a tick in the recording: scores, thresholds, waypoint, docking
        plan."""
        if self.recorder is None:
            return
        board = self.executive.scope
        plan = board.get(DOCKING_PLAN) if DOCKING_PLAN in board else None
        self.recorder.tree_step(
            self.sim.time,
            self.executive.blackboard(),
            self._conditions,
            self.guidance.active,
            plan,
            self.loc.estimate().position,
        )

    def _running_leaf(self) -> str:
        running = [
            n
            for n in self.executive.root.iterate()
            # py_trees types iterate() for its base class; the executive builds only BtNodes
            if isinstance(n, BtNode) and n.result is Status.RUNNING and not n.children
        ]
        return running[-1].name if running else ""

    def _summary(self, outcome: Outcome, status: Status, wall: float) -> dict[str, Any]:
        docked = self.judge.finish(self.sim.time)
        health = self.loc.health()
        sensors = self.sensors.counters()
        for name, rejected in health.rejected.items():
            sensors.setdefault(name, {})["rejected_by_estimator"] = rejected
        blackboard = {
            k: v
            for k, v in self.executive.blackboard().items()
            if isinstance(v, (bool, int, float, str))
        }
        return {
            "outcome": outcome,
            "tree_status": status.value,
            "last_error": str(self.executive.faults[-1]) if self.executive.faults else None,
            "errors": [str(d) for d in self.executive.faults],
            "seed": self.opts.seed,
            "sim_time_s": round(self.sim.time, 6),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(self.sim.time / wall, 2) if wall > 0 else None,
            "wall_time_breakdown_s": {k: round(v, 3) for k, v in self.wall_breakdown.items()},
            "blackboard": blackboard,
            "localization": {
                "position_error_m": self.position_error.as_dict(),
                "heading_error_deg": self.heading_error.as_dict(),
                "reinitializations": health.reinitializations,
                "reanchorings": [
                    {
                        k: round(v, 4) if isinstance(v, float) else v
                        for k, v in dataclasses.asdict(r).items()
                    }
                    for r in self.loc.reanchorings
                ],
                "covariance_repairs": health.covariance_repairs,
            },
            "sensors": sensors,
            "faults": [dataclasses.asdict(f) for f in self.schedule.faults],
            "events": sorted(self.events + self.judge.events, key=lambda e: e["t"]),
            "docked": docked,
            "attempts": [a.as_dict() for a in self.judge.attempts],
        }


def run(opts: RunOptions, progress=None) -> dict[str, Any]:
    """Load, build and execute one run (bad input raises :class:`icedock.config.InputError`)."""
    return Run(opts).execute(progress)
