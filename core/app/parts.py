"""The named parts one run is made of, each built from configuration.

    World            truth: the scenario realised in MuJoCo, its faults, the sensors, the judge
    Told             what the vehicle is told: the tags, the dock pose, its start and its prior
    VehicleSoftware  the vehicle's side: localization, guidance, controller, feeds, the tree
    Evaluation       truth − estimate for the summary, and the listeners that want it

:class:`icedock.app.runtime.Run` composes them; its loop only schedules them.  The order in
which they are built matters only through the seed's named random streams
(:func:`icedock.streams.stream`), so it does not matter at all: each part draws from its own.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from icedock.app.judge import DockingJudge
from icedock.behaviors.clock import ManualClock
from icedock.behaviors.node import Status
from icedock.config import Ranged
from icedock.contracts import (
    DVL_POSITION_B,
    CalibrationPrior,
    CameraModel,
    CameraSample,
    DockContactSample,
    DockPose,
    OperatingArea,
    PoseEstimate,
    Sample,
    TagPrior,
    UsblSample,
    UsblTransceiverPrior,
    VehicleGeometry,
    euler_to_matrix,
    matrix_to_euler,
    rotvec_to_matrix,
    wrap_angle,
)
from icedock.estimation.config import LocalizationConfig, with_rig
from icedock.estimation.service import LocalizationSetup
from icedock.missions.executive import Executive
from icedock.missions.model import Mission
from icedock.sim.dock import DOCK_BODY
from icedock.sim.faults import FaultSchedule, WorldFaults, faulted_dock_pose, faulted_tag_priors
from icedock.sim.scenario import JITTER_AXES, Scenario, Start, realise
from icedock.sim.sensing import CameraMode
from icedock.sim.sensor_suite import SensorSuite
from icedock.sim.simulator import Simulator
from icedock.sim.usbl import UsblBase
from icedock.sim.world import basin_world
from icedock.streams import stream
from icedock.vehicle.control import ControlConfig, Controller
from icedock.vehicle.feeds import DetectionFeed, DockContactFeed
from icedock.vehicle.guidance import GuidanceService
from icedock.vehicle.model import max_acceleration
from icedock.vehicle.params import Mismatch, VehicleParams, draw_truth
from scipy.spatial.transform import Rotation

REST_PUSH_N = 10.0  # N: the push on the end stop while resting (FinishDocking's surge_force_n)


@dataclass(frozen=True)
class StartPrior(Ranged):
    """The vehicle's initial uncertainty (1σ): the scenario's stated start jitter, never below
    these floors; a start in the dock is known to the floors (it is placed from the told dock).

    A start in the dock begins with a rest: the vehicle presses on the end stop for
    ``dock_rest_s`` (pushed as FinishDocking pushes, so as every later sequence starts) while
    the INS aligns over the rest's last ``localization.alignment_duration``; the tree's first
    tick follows it.  Placed in the dock, the vehicle settles for about 2 s (it floats up 2 cm
    and heels to 1.5° roll and 1.6° pitch in the basin), so the rest is twice the alignment.
    """

    position_m: float = field(default=0.05, metadata={"min": 0.0, "unit": "m"})
    dock_rest_s: float = field(default=4.0, metadata={"min": 0.0, "unit": "s"})
    level_deg: float = field(default=1.0, metadata={"min": 0.0, "unit": "deg"})  # roll, pitch
    heading_deg: float = field(default=1.0, metadata={"min": 0.0, "unit": "deg"})
    velocity_mps: float = field(default=0.01, metadata={"min": 0.0, "unit": "m/s"})


def vehicle_geometry(nominal: VehicleParams) -> VehicleGeometry:
    """The nose tip (the point that docks) and hull radius, from the nominal parameters."""
    return VehicleGeometry(np.array([nominal.length / 2.0, 0.0, 0.0]), nominal.diameter / 2.0)


START_CUT_M = 0.005  # the depth a start's hull may touch a solid by (a start on the floor)


class StartInSolid(ValueError):
    """The scenario's start puts the hull inside a solid."""


class World:
    """The world as it is (truth): the realised scenario in MuJoCo with the truth vehicle, the
    world-side faults, the sensors that turn it into samples, and the judge at the dock."""

    def __init__(
        self,
        scenario: Scenario,
        schedule: FaultSchedule,
        nominal: VehicleParams,
        mismatch: Mismatch,
        camera_mode: CameraMode,
        seed: int,
    ):
        rho = scenario.basin.water_density
        nose = vehicle_geometry(nominal).nose_b[0]
        self.scenario, self.schedule, self.seed = scenario, schedule, seed
        self.realisation = realise(scenario, stream(seed, "world"), nose_offset=nose)
        truth = draw_truth(nominal, mismatch, stream(seed, "truth"), rho)
        r = self.realisation
        # the camera and the DVL as mounted: the nominal mountings off by the calibration draw
        lever, turn = r.camera_mount_error
        nominal_camera = CameraModel()
        self.camera = dataclasses.replace(
            nominal_camera,
            position_b=tuple(np.add(nominal_camera.position_b, lever)),
            mount_rotvec_b=tuple(turn),
        )
        xml = basin_world(self.realisation, truth, self.camera)
        self.sim = Simulator(xml, truth, rho, self.realisation.current_ned)
        self._refuse_a_start_in_a_solid()
        self.faults = WorldFaults(self.sim, schedule)
        dock = scenario.dock
        self.sensors = SensorSuite(
            self.sim,
            scenario.sensors,
            camera_mode=camera_mode,
            tags=self.realisation.true_tags,
            usbl_base=UsblBase(
                *r.true_usbl,
                surveyed=r.surveyed_usbl,
            ),
            dvl_alignment=rotvec_to_matrix(r.dvl_mount_error[1]),
            dvl_lever_error=r.dvl_mount_error[0],
            water_density=rho,
            atmospheric_pressure=scenario.basin.atmospheric_pressure,
            seed=seed,
            faults=schedule,
            camera_model=self.camera,
            dock_switch_threshold=dock.switch_threshold,
        )
        self.judge = DockingJudge(self.sim, dock, nose, truth.diameter / 2.0)

    def _refuse_a_start_in_a_solid(self) -> None:
        """StartInSolid if any seed's start would put the hull into a wall, the floor, the ice
        or the dock's solids: such a run built and flew, MuJoCo throwing the vehicle out at
        its first step, and reported a success 20 m off its estimate."""
        start = self.scenario.start
        if start.docked:  # in the dock, its nose on the end stop: the dock's own solids hold it
            r = self.realisation
            cuts = self.sim.solids_cut(r.start_position, r.start_c_b_n, START_CUT_M, DOCK_BODY)
            if cuts:
                (geom, depth), *_ = cuts
                raise StartInSolid(
                    f"the hull in the dock would be {depth:.2f} m inside '{geom}': the dock"
                    " is placed too close to it"
                )
            return
        for i, (position, yaw) in enumerate(start.extremes(self.scenario.dock)):
            cuts = self.sim.solids_cut(position, euler_to_matrix(0.0, 0.0, yaw), START_CUT_M)
            if cuts:
                (geom, depth), *_ = cuts
                where = ", ".join(f"{round(x, 3) + 0.0:g}" for x in position)
                jitter = f"±{start.position_jitter_m:g} m, ±{start.yaw_jitter_deg:g}°"
                raise StartInSolid(
                    f"the hull would start {depth:.2f} m inside '{geom}' at NED [{where}] m,"
                    f" heading {np.rad2deg(wrap_angle(yaw)):.1f}°"
                    + (f" (a seed's start, within the jitter {jitter})" if i else "")
                )

    def calibration_record(self) -> dict[str, Any]:
        """The calibrations of this run for a log: the scenario's σ, what the USBL base was told
        of its transceiver, and the true errors of the told calibrations (truth: evaluation
        only, never the vehicle's)."""
        r, cal = self.realisation, self.scenario.calibration
        (p_true, c_true), (p_told, c_told) = r.true_usbl, r.surveyed_usbl
        return {
            "sigma": dataclasses.asdict(cal),
            "usbl_transceiver_told": {"position": p_told.tolist(), "c_t_n": c_told.tolist()},
            "truth_errors": {
                "usbl_position_m": (p_told - p_true).tolist(),
                "usbl_rotvec_rad": Rotation.from_matrix(c_told @ c_true.T).as_rotvec().tolist(),
                "camera_lever_arm_m": r.camera_mount_error[0].tolist(),
                "camera_rotvec_rad": r.camera_mount_error[1].tolist(),
                "dvl_lever_arm_m": r.dvl_mount_error[0].tolist(),
                "dvl_rotvec_rad": r.dvl_mount_error[1].tolist(),
            },
        }

    def command(self, u: np.ndarray) -> np.ndarray:
        """The controller's thruster commands, through the thruster faults, to the thrusters
        until the next command; returns what the thrusters got."""
        applied = self.faults.apply_thruster_faults(u, self.sim.time)
        self.sim.command(applied)
        return applied

    def step(self) -> None:
        """One physics step, then the world-side faults (current, snag)."""
        self.sim.step()
        self.faults.update(self.sim)

    def close(self) -> None:
        """Free the camera's renderer (render mode), at the end of the run."""
        self.sensors.close()


@dataclass(frozen=True)
class Told:
    """What the vehicle is told of the world: truth off by the seeded calibration draw, and by
    the calibration faults on top; its nominal start and the prior on it."""

    tags: list[TagPrior]
    dock: DockPose
    start_position: np.ndarray
    start_yaw: float
    start_covariance: np.ndarray  # 9×9 over (δp, δθ, δv)
    camera: CameraModel = CameraModel()  # the nominal mounting (the real one: World.camera)
    calibration: CalibrationPrior = CalibrationPrior()  # the USBL's survey, DVL's, camera's σ
    rest_s: float = 0.0  # s resting in the dock from t = 0 before the start (0: no rest)
    # the scenario's sensors as specified: the DVL head's nominal lever arm (the real one is
    # off by the calibration draw) and the IMU's rate
    dvl_position_b: tuple[float, float, float] = DVL_POSITION_B
    imu_rate_hz: float = 100.0
    area: OperatingArea | None = None  # the water, as a map tells it (None: not told)

    def localization(self, cfg: LocalizationConfig) -> LocalizationConfig:
        """``cfg`` with the rig as told (:func:`~icedock.estimation.config.with_rig`)."""
        return with_rig(cfg, self.dvl_position_b, self.imu_rate_hz)

    @classmethod
    def of(cls, world: World, nominal: VehicleParams, prior: StartPrior) -> Told:
        """The told calibration from the world's realisation and the run's faults."""
        r, schedule = world.realisation, world.schedule
        surveyed_position, surveyed_yaw = r.calibrated_dock
        p_dock, c_dock = faulted_dock_pose(
            surveyed_position, euler_to_matrix(0.0, 0.0, surveyed_yaw), schedule
        )
        tags = faulted_tag_priors(r.calibrated_tags, schedule)
        sigma = world.scenario.calibration
        dock = DockPose(
            p_dock,
            float(np.arctan2(c_dock[1, 0], c_dock[0, 0])),
            tuple(sorted(t.tag_id for t in tags)),
            sigma.sigma_position_m,
            float(np.deg2rad(sigma.sigma_angle_deg)),
        )
        start = world.scenario.start
        # a start in the dock is placed from the told dock pose; the others are nominal
        nose = vehicle_geometry(nominal).nose_b[0]
        position, yaw = start.pose(dock if start.docked else world.scenario.dock, nose)
        sigma_p = (
            prior.position_m if start.docked else max(start.position_jitter_m, prior.position_m)
        )
        yaw_deg = (
            prior.heading_deg if start.docked else max(start.yaw_jitter_deg, prior.heading_deg)
        )
        if not start.docked:
            position, yaw = _off_by_the_floor(position, yaw, start, prior, world.seed)
        level = np.deg2rad(prior.level_deg) ** 2
        cov = np.diag(
            [sigma_p**2] * 3
            + [level] * 2
            + [np.deg2rad(yaw_deg) ** 2]
            + [prior.velocity_mps**2] * 3
        )
        calibration = CalibrationPrior(
            UsblTransceiverPrior(
                r.surveyed_usbl[0].copy(),
                sigma.usbl.sigma_position_m,
                float(np.deg2rad(sigma.usbl.sigma_angle_deg)),
            ),
            float(np.deg2rad(sigma.dvl.sigma_angle_deg)),
            float(np.deg2rad(sigma.camera.sigma_angle_deg)),
        )
        return cls(
            tags,
            dock,
            np.asarray(position, float),
            float(yaw),
            cov,
            calibration=calibration,
            rest_s=prior.dock_rest_s if start.docked else 0.0,
            dvl_position_b=world.scenario.sensors.dvl.position_b,
            imu_rate_hz=world.scenario.sensors.imu.rate_hz,
            area=world.scenario.operating_area(),
        )


def _off_by_the_floor(
    position: np.ndarray, yaw: float, start: Start, prior: StartPrior, seed: int
) -> tuple[np.ndarray, float]:
    """The nominal start the vehicle is told, off by a seeded draw where the scenario places
    it within less than the prior's floor: the true start is the nominal one jittered uniformly
    (1σ of jitter/√3 per axis), and the draw tops the error up to the floor's σ that the
    vehicle is told.  Without it, a scenario without jitter told the vehicle its true start."""
    rng = stream(seed, "told start")
    spread = start.position_jitter_m * JITTER_AXES / np.sqrt(3.0)
    if start.position_jitter_m < prior.position_m:
        position = position + rng.normal(0.0, np.sqrt(prior.position_m**2 - spread**2))
    if start.yaw_jitter_deg < prior.heading_deg:
        rest = np.sqrt(prior.heading_deg**2 - start.yaw_jitter_deg**2 / 3.0)
        yaw = yaw + float(np.deg2rad(rng.normal(0.0, rest)))
    return position, yaw


class VehicleSoftware:
    """Everything that runs on the vehicle: the localization service, guidance, the controller,
    the feeds the leaves read and the tree.  Built from what it is told and the nominal
    parameters only; it never holds a simulator object (tests/test_boundaries.py)."""

    def __init__(
        self,
        mission: Mission,
        told: Told,
        nominal: VehicleParams,
        localization: LocalizationConfig,
        control: ControlConfig,
    ):
        # the density the vehicle believes (its depth conversion's), not the water's own
        bound = max_acceleration(nominal, localization.pressure.water_density)
        self.setup = LocalizationSetup(
            told.localization(localization),
            tuple(told.tags),
            told.camera,
            (float(bound[0]), float(bound[1]), float(bound[2])),
            told.start_position,
            told.start_yaw,
            told.start_covariance,
            told.calibration,
            told.rest_s,
        )
        self.loc = self.setup.build()
        self.controller = Controller(nominal, control)
        self.guidance = GuidanceService(self.loc)
        self._holding_start = False
        self._hold_start()
        self.detections, self.dock_contact = DetectionFeed(), DockContactFeed()
        self._to_localization: tuple[Callable[[Any], None], ...] = (self.loc.push,)
        # the sample types read by more than localization: camera frames by the leaves'
        # detection feed too, the dock's switch by its feed too (the DockContact checker)
        self.routes: dict[type[Sample], tuple[Callable[[Any], None], ...]] = {
            CameraSample: (self.detections.push, self.loc.push),
            DockContactSample: (self.dock_contact.push, self.loc.push),
        }
        self.clock = ManualClock()  # tells the leaves the time, and nothing else of the simulator
        # the tree appends (node, status) here as it ticks; the runtime reads it after each
        # tick, so nothing the leaves can reach leads back to the runtime (and to truth)
        self.status_changes: list[tuple[Any, Status]] = []
        changes = self.status_changes
        self.executive = Executive(
            mission,
            clock=self.clock,
            localization=self.loc,
            guidance=self.guidance,
            dock=told.dock,
            detections=self.detections,
            dock_contact=self.dock_contact,
            body=vehicle_geometry(nominal),
            area=told.area,
            on_status=lambda node, status: changes.append((node, status)),
        )

    def receive(self, sample: Sample) -> None:
        """A sample at its arrival, to whoever reads its type (:attr:`routes`; localization
        for the rest)."""
        for deliver in self.routes.get(type(sample), self._to_localization):
            deliver(sample)

    def estimate(self, t: float) -> PoseEstimate | None:
        """Fuse what has arrived by ``t``; the estimate now (None while resting in the dock
        before the start, as the INS aligns)."""
        self.loc.advance(t)
        self._hold_start()
        return self.loc.estimate() if self.loc.initialized else None

    def rest_command(self) -> np.ndarray:
        """The thruster commands while resting in the dock before the start: an open-loop
        push on the end stop, nothing else (there is no estimate yet to hold)."""
        allocator = self.controller.allocator
        force, _ = allocator.allocate(np.array([REST_PUSH_N, 0.0, 0.0, 0.0, 0.0, 0.0]))
        return force / allocator.f_max

    def _hold_start(self) -> None:
        """Hold the start pose from the first estimate on, until the tree commands."""
        if self.loc.initialized and not self._holding_start:
            self._holding_start = True
            self.guidance.hold()

    def control(self, est: PoseEstimate) -> np.ndarray:
        """The thruster commands the guidance reference and the controller make of ``est``."""
        ref = self.guidance.reference(est.position, est.c_b_n, self.controller.dt)
        nu = np.concatenate([est.velocity_b, est.angular_rate_b])
        return self.controller.update(est.position, est.c_b_n, nu, ref)

    def tick(self, t: float) -> Status:
        """The tree's tick at simulation time ``t``."""
        self.clock.set(t)
        return self.executive.tick()


CONVERGED_AFTER_S = 10.0  # s: the summary's "after convergence" figures start here


@dataclass
class ErrorStats:
    """A non-negative error at the control rate: mean, max, final and percentiles, over the
    run and after the first CONVERGED_AFTER_S seconds (the start offset, the told dock's error
    at t = 0, says nothing about the filter)."""

    values: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    start_s: float = 0.0  # when the estimate began (after a rest in the dock)

    def add(self, t: float, e: float) -> None:
        """The error ``e`` (in the series' own unit) at time ``t``."""
        self.times.append(t)
        self.values.append(e)

    @property
    def final(self) -> float | None:
        """The newest error (None before any: 0 would read as a perfect estimate)."""
        return self.values[-1] if self.values else None

    def as_dict(self) -> dict[str, Any]:
        """{mean, max, final, p50, p95, after_convergence: {mean, max, p95}}."""
        x = np.asarray(self.values)
        late = x[np.asarray(self.times) >= self.start_s + CONVERGED_AFTER_S]

        def stats(v: np.ndarray, *keys: str) -> dict[str, float | None]:
            if not len(v):
                return dict.fromkeys(keys)
            figures = {
                "mean": float(np.mean(v)),
                "max": float(np.max(v)),
                "p50": float(np.percentile(v, 50)),
                "p95": float(np.percentile(v, 95)),
            }
            return {k: figures[k] for k in keys}

        return {
            **stats(x, "mean", "max", "p50", "p95"),
            "final": self.final,
            "after_convergence": stats(late, "mean", "max", "p95"),
        }


@dataclass
class Evaluation:
    """Truth − estimate at the control rate, for the summary only (never fed back), and the
    listeners fn(t, truth, estimate) of tests and tools that want the series."""

    position_error: ErrorStats = field(default_factory=ErrorStats)
    heading_error: ErrorStats = field(default_factory=ErrorStats)
    listeners: list[Callable[[float, Any, PoseEstimate], None]] = field(default_factory=list)

    @classmethod
    def from_start(cls, start_s: float) -> Evaluation:
        """The evaluation of an estimate that begins at ``start_s`` (after a rest in the dock)."""
        return cls(ErrorStats(start_s=start_s), ErrorStats(start_s=start_s))

    def sample(self, t: float, truth: Any, est: PoseEstimate) -> None:
        """At the control rate: the position error (m) and heading error (deg) of ``est``, then
        the listeners."""
        self.position_error.add(t, float(np.linalg.norm(truth.position - est.position)))
        yaw_t, yaw_e = matrix_to_euler(truth.c_b_n)[2], matrix_to_euler(est.c_b_n)[2]
        self.heading_error.add(t, float(abs(np.rad2deg(wrap_angle(yaw_t - yaw_e)))))
        for listener in self.listeners:
            listener(t, truth, est)


@dataclass
class Received:
    """What reached the vehicle, for the summary's sensors section: the USBL fixes' delay (time
    of validity to arrival) and the camera frames with the detections in them, per tag id."""

    usbl_fixes: int = 0
    usbl_delay_total_s: float = 0.0
    camera_frames: int = 0
    camera_detections: dict[int, int] = field(default_factory=dict)

    def count(self, sample: Sample) -> None:
        """Tally a sample at its arrival; only USBL fixes and camera frames are counted."""
        if isinstance(sample, UsblSample):
            self.usbl_fixes += 1
            self.usbl_delay_total_s += sample.t_arrival - sample.t_valid
        elif isinstance(sample, CameraSample):
            self.camera_frames += 1
            for tag in sample.tags:
                self.camera_detections[tag.tag_id] = self.camera_detections.get(tag.tag_id, 0) + 1

    def add_to(self, sensors: dict[str, dict[str, Any]]) -> None:
        """Into the summary's ``sensors`` (keys present even when nothing arrived)."""
        usbl = sensors.setdefault("usbl", {})
        usbl["fixes_received"] = self.usbl_fixes
        usbl["mean_delay_s"] = (
            round(self.usbl_delay_total_s / self.usbl_fixes, 4) if self.usbl_fixes else None
        )
        camera = sensors.setdefault("camera", {})
        camera["frames_received"] = self.camera_frames
        camera["detections_by_tag"] = {str(k): v for k, v in sorted(self.camera_detections.items())}
