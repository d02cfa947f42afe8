"""All of the vehicle's simulated sensors behind one object the runtime drives.

    suite = SensorSuite(sim, config, camera_mode="geometric", tags=tag_truth,
                        usbl_base_position=dock_position, seed=seed, faults=schedule)
    while running:
        sim.step()
        for sample in suite.poll(sim):      # samples whose t_arrival has been reached, in order
            localization.add(sample)

Each sensor fires at its own rate (the first poll at or after each due time) and hands back
samples stamped with their time of validity and arrival; the suite holds them until their
arrival time.  A poll with no sensor due costs a few float comparisons.  Each sensor's noise
comes from its own stream (:func:`icedock.streams.stream`), each fault's from another.

Configuration is one YAML section (``load(SensorsConfig, path, section="sensors")``)::

    sensors:
      imu: {preset: mti}
      dvl: {rate_hz: 8, max_altitude_m: 50}
      camera: {visibility_m: 6.0}
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Literal, Protocol, Sequence

from icedock.contracts import CameraModel, CameraSample, Sample, TagPrior
from icedock.sim.dock_contact import DockContactConfig, DockContactSensor
from icedock.sim.dvl import Dvl, DvlConfig
from icedock.sim.faults import FaultSchedule, MarkerOcclusion, Turbidity
from icedock.sim.geometric_camera import GeometricCamera, GeometricCameraParams
from icedock.sim.imu import Imu, ImuConfig
from icedock.sim.pressure import PressureConfig, PressureSensor
from icedock.sim.sensing import Schedule, ScheduledSensor, SensorCounters, read_truth
from icedock.sim.usbl import Usbl, UsblConfig
from icedock.streams import stream

if TYPE_CHECKING:  # imported at run time only when rendering (it loads the GL stack)
    from icedock.sim.camera import RenderedCamera

CameraMode = Literal["render", "geometric", "off"]


@dataclass(frozen=True)
class CameraConfig:
    """The ``camera`` section: rate, latency, water and the geometric model (both modes)."""

    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 60.0, "unit": "Hz"})
    # exposure to detections out
    latency_s: float = field(default=0.05, metadata={"min": 0.0, "unit": "s"})
    # None: clear water
    visibility_m: float | None = field(default=None, metadata={"min": 0.01, "unit": "m"})
    name: str = "front"  # the MuJoCo camera rendered in "render" mode
    geometric: GeometricCameraParams = field(default_factory=GeometricCameraParams)


@dataclass(frozen=True)
class SensorsConfig:
    """The ``sensors`` section: one subsection per sensor (see the module docstring)."""

    imu: ImuConfig = field(default_factory=ImuConfig)
    dvl: DvlConfig = field(default_factory=DvlConfig)
    pressure: PressureConfig = field(default_factory=PressureConfig)
    usbl: UsblConfig = field(default_factory=UsblConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    dock_contact: DockContactConfig = field(default_factory=DockContactConfig)


class CountedSensor(Protocol):
    """A sensor as the run summary sees it: its counters."""

    counters: SensorCounters


class Camera(ScheduledSensor[CameraConfig]):
    """The front camera at its rate, rendered or geometric, with the camera-side faults."""

    NAME = "camera"

    def __init__(
        self,
        sim,
        config: CameraConfig,
        mode: CameraMode,
        model: CameraModel,
        tags: Sequence[TagPrior],
        rng,
        faults: FaultSchedule,
    ):
        super().__init__(config)
        self.faults = faults
        self.mode = mode
        self._visibility = config.visibility_m
        self.impl: RenderedCamera | GeometricCamera
        if mode == "render":
            from icedock.sim.camera import RenderedCamera  # the GL stack only when rendering

            self.impl = RenderedCamera(sim.model, config.name, model, visibility=self._visibility)
        else:
            if not tags:
                raise ValueError("the geometric camera needs the tags' true poses (tags=...)")
            self.impl = GeometricCamera(
                sim.model,
                model,
                tags,
                exclude_body=sim.hydro.body,
                rng=rng,
                visibility=self._visibility,
                params=config.geometric,
            )

    def _update_visibility(self, t: float) -> None:
        faults = self.faults.active(Turbidity, t)
        wanted = min(
            [f.visibility_m for f in faults]
            + ([self.config.visibility_m] if self.config.visibility_m else []),
            default=None,
        )
        if wanted != self._visibility:
            self._visibility = wanted
            self.impl.set_visibility(wanted)

    def measure(self, data, truth) -> CameraSample:
        """One frame: turbidity faults set the water first, occlusion faults remove tags after."""
        self._update_visibility(truth.t)
        # impl is the geometric camera exactly when mode is not "render" (set once, above)
        if isinstance(self.impl, GeometricCamera):
            sample = self.impl.sample(data, truth.position, truth.c_b_n, self.config.latency_s)
        else:
            sample = self.impl.sample(data, self.config.latency_s)
        self.counters.produced += 1
        occlusions = self.faults.active(MarkerOcclusion, truth.t)
        if occlusions:
            kept = tuple(o for o in sample.tags if not any(f.covers(o.tag_id) for f in occlusions))
            self.counters.dropped["fault_occlusion"] += len(sample.tags) - len(kept)
            sample = CameraSample(t_valid=sample.t_valid, t_arrival=sample.t_arrival, tags=kept)
        return sample

    @property
    def last_image(self):
        """The newest rendered frame (RGB), or None in geometric mode."""
        return None if isinstance(self.impl, GeometricCamera) else self.impl.last_image

    def last_projections(self) -> list[tuple[int, object]]:
        """(tag id, true corner pixels) of the newest frame's tags in geometric mode (else
        empty)."""
        if isinstance(self.impl, GeometricCamera):
            return [(v.tag_id, v.pixels) for v in self.impl.last_views]
        return []

    def close(self) -> None:
        """Free the renderer (render mode; the geometric camera holds nothing to free)."""
        if not isinstance(self.impl, GeometricCamera):
            self.impl.close()


class SensorSuite:
    """IMU, DVL, pressure, USBL, camera and dock contact of one run; see the module docstring."""

    def __init__(
        self,
        sim,
        config: SensorsConfig = SensorsConfig(),
        *,
        camera_mode: CameraMode = "render",
        tags: Sequence[TagPrior] = (),
        usbl_base_position: Sequence[float] | None = None,
        water_density: float = 1000.0,
        atmospheric_pressure: float = 101325.0,
        seed: int = 0,
        faults: FaultSchedule | None = None,
        camera_model: CameraModel = CameraModel(),
        dock_switch_threshold: float | None = None,
    ):
        """``tags``: the tags' *true* poses (geometric camera only); ``usbl_base_position``:
        the base transceiver in n (None: no USBL); ``faults``: the run's schedule (its seed is
        the fault streams' seed); ``dock_switch_threshold``: the end-stop switch's closing
        force, N (None: no dock-contact sensor)."""
        self.faults = faults if faults is not None else FaultSchedule((), seed)
        body = sim.hydro.body
        self.imu = Imu(config.imu, stream(seed, Imu.NAME), self.faults)
        self.dvl = Dvl(config.dvl, sim.model, body, stream(seed, Dvl.NAME), self.faults)
        self.pressure = PressureSensor(
            config.pressure,
            water_density,
            atmospheric_pressure,
            stream(seed, PressureSensor.NAME),
            self.faults,
        )
        self.usbl = (
            None
            if usbl_base_position is None
            else Usbl(config.usbl, usbl_base_position, body, stream(seed, Usbl.NAME), self.faults)
        )
        self.camera = (
            None
            if camera_mode == "off"
            else Camera(
                sim,
                config.camera,
                camera_mode,
                camera_model,
                tags,
                stream(seed, Camera.NAME),
                self.faults,
            )
        )
        self.dock_contact = (
            None
            if dock_switch_threshold is None
            else DockContactSensor(
                config.dock_contact,
                sim.model,
                dock_switch_threshold,
                stream(seed, DockContactSensor.NAME),
            )
        )
        self._pending: list[tuple[float, int, Sample]] = []
        self._order = itertools.count()
        # fn(sensor name, sample) at measurement time, before latency and loss: the recording's
        # view of the truth side (beams, images); nothing the vehicle sees goes through it
        self.listeners: list[Callable[[str, Sample], None]] = []

    @property
    def sensors(self) -> dict[str, CountedSensor]:
        """The sensors this run has, by name (the optional ones only when configured)."""
        found: dict[str, CountedSensor | None] = {
            "imu": self.imu,
            "dvl": self.dvl,
            "pressure": self.pressure,
            "usbl": self.usbl,
            "camera": self.camera,
            "dock_contact": self.dock_contact,
        }
        return {name: s for name, s in found.items() if s is not None}

    def poll(self, sim) -> list[Sample]:
        """Call after every physics step: the samples whose arrival time has now come, in
        arrival order."""
        t = sim.time
        truth = None
        made: list[Sample] = []
        for sensor in (self.imu, self.dvl, self.pressure, self.camera, self.dock_contact):
            if sensor is None or not sensor.schedule.due(t):
                continue
            truth = truth or read_truth(sim)
            sample = sensor.measure(sim.data, truth)
            if sample is not None:  # None: lost on the way (counted by the sensor)
                made.append(sample)
                for listener in self.listeners:
                    listener(sensor.NAME, sample)
        if self.usbl is not None:
            made.extend(self.usbl.poll(sim.data))
        for s in made:
            heapq.heappush(self._pending, (s.t_arrival, next(self._order), s))
        out = []
        while self._pending and self._pending[0][0] <= t + Schedule.EPS:
            out.append(heapq.heappop(self._pending)[2])
        return out

    def counters(self) -> dict[str, dict]:
        """Per sensor: samples produced, dropped by reason, outliers injected."""
        return {name: s.counters.as_dict() for name, s in self.sensors.items()}

    def close(self) -> None:
        """Free the camera's renderer, if there is one."""
        if self.camera is not None:
            self.camera.close()
