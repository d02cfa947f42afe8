"""All of the vehicle's simulated sensors behind one object the runtime drives.

    suite = SensorSuite(sim, config, camera_mode="geometric", tags=tag_truth,
                        usbl_base=UsblBase.at(dock_position), seed=seed, faults=schedule)
    while running:
        sim.step()
        for sample in suite.poll(sim):      # samples whose t_arrival has been reached, in order
            localization.add(sample)

The sensors are the ones declared in :data:`SENSORS` (each module's :class:`SensorSpec`), built
for the run from their config section and the run's :class:`SensorSetup`; a sensor whose world
fact is missing (no USBL base, no dock switch, camera "off") is left out.  Each fires at its own
rate (the first poll at or after each due time) and hands back samples stamped with their time
of validity and arrival; the suite holds them until their arrival time.  A poll with no sensor
due costs a few float comparisons.  Each sensor's noise comes from its own stream
(:func:`icedock.streams.stream`), each fault's from another.

Configuration is one YAML section (``load(SensorsConfig, path, section="sensors")``), one
subsection per declared sensor::

    sensors:
      imu: {preset: mti}
      dvl: {rate_hz: 8, max_altitude_m: 50}
      camera: {visibility_m: 6.0}
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import field, make_dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from icedock.contracts import CameraModel, Sample, TagPrior
from icedock.sim import dock_contact, dvl, front_camera, imu, pressure, usbl
from icedock.sim.faults import FaultSchedule
from icedock.sim.sensing import (
    CameraMode,
    PolledSensor,
    Schedule,
    SensorSetup,
    SensorSpec,
    Truth,
    read_truth,
)
from icedock.sim.usbl import UsblBase

# Every sensor a run can have, in the order the suite polls them (the order samples made at
# the same instant are handed on in).  Adding a sensor: its module, and one entry here.
SENSORS: tuple[SensorSpec[Any], ...] = (
    imu.SENSOR,
    dvl.SENSOR,
    pressure.SENSOR,
    front_camera.SENSOR,
    dock_contact.SENSOR,
    usbl.SENSOR,
)

# The ``sensors`` section: one field per declared sensor, named as it, of its config type
# (generated, so to mypy it is Any; at run time a frozen dataclass that config.load builds)
if TYPE_CHECKING:
    SensorsConfig = Any
else:
    SensorsConfig = make_dataclass(
        "SensorsConfig",
        [(spec.name, spec.config, field(default_factory=spec.config)) for spec in SENSORS],
        frozen=True,
    )
    SensorsConfig.__module__ = __name__
    SensorsConfig.__doc__ = "The ``sensors`` section: one subsection per sensor in ``SENSORS``."


class SensorSuite:
    """The declared sensors of one run (see the module docstring), polled after every step."""

    def __init__(
        self,
        sim,
        config: Any = None,
        *,
        camera_mode: CameraMode = "render",
        tags: Sequence[TagPrior] | None = None,
        usbl_base: UsblBase | None = None,
        dvl_alignment: np.ndarray | None = None,
        dvl_lever_error: np.ndarray | None = None,
        water_density: float = 1000.0,
        atmospheric_pressure: float = 101325.0,
        seed: int = 0,
        faults: FaultSchedule | None = None,
        camera_model: CameraModel = CameraModel(),
        dock_switch_threshold: float | None = None,
        specs: Sequence[SensorSpec[Any]] = SENSORS,
    ):
        """``config``: a :data:`SensorsConfig` (None: every sensor's defaults); the keywords
        are the :class:`SensorSetup` (``faults``: the run's schedule, whose seed is the fault
        streams' seed); ``specs``: the sensors to build, in polling order (tests and tools
        may add their own; one without a field in ``config`` gets its config's defaults)."""
        self.faults = faults if faults is not None else FaultSchedule((), seed)
        setup = SensorSetup(
            sim=sim,
            seed=seed,
            faults=self.faults,
            camera_mode=camera_mode,
            camera_model=camera_model,
            tags=tags,
            usbl_base=usbl_base,
            dvl_alignment=dvl_alignment,
            dvl_lever_error=dvl_lever_error,
            water_density=water_density,
            atmospheric_pressure=atmospheric_pressure,
            dock_switch_threshold=dock_switch_threshold,
        )
        # the sensors of this run by name, in polling order (the left-out ones absent)
        self.sensors: dict[str, PolledSensor] = {}
        names = [spec.name for spec in specs]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:  # the later would replace the earlier, its counters and its samples unseen
            raise ValueError(f"sensor {', '.join(repr(n) for n in twice)} declared twice")
        for spec in specs:
            section = getattr(config, spec.name, None)
            sensor = spec.build(section if section is not None else spec.config(), setup)
            if sensor is not None:
                self.sensors[spec.name] = sensor
        self._polled = tuple(self.sensors.values())
        self._sim = sim
        self._truth: tuple[float, Truth] | None = None  # the truth of the last step read
        self._pending: list[tuple[float, int, Sample]] = []
        self._order = itertools.count()
        # fn(sensor name, sample) as each sample is made, before latency and loss: the
        # recording's view of the truth side (beams, images); nothing the vehicle sees goes
        # through it
        self.listeners: list[Callable[[str, Sample], None]] = []

    def get(self, name: str) -> Any:
        """The sensor called ``name`` in this run, or None (not declared, or left out)."""
        return self.sensors.get(name)

    def poll(self, sim) -> list[Sample]:
        """Call after every physics step: the samples whose arrival time has now come, in
        arrival order."""
        t = sim.time
        self._sim = sim
        truth = self._truth_now
        for sensor in self._polled:
            for sample in sensor.poll(sim, t, truth):
                heapq.heappush(self._pending, (sample.t_arrival, next(self._order), sample))
                for listener in self.listeners:
                    listener(sensor.NAME, sample)
        out = []
        while self._pending and self._pending[0][0] <= t + Schedule.EPS:
            out.append(heapq.heappop(self._pending)[2])
        return out

    def _truth_now(self) -> Truth:
        """The truth of this step, read once for all sensors, and only if one samples."""
        t = self._sim.time
        if self._truth is None or self._truth[0] != t:
            self._truth = (t, read_truth(self._sim))
        return self._truth[1]

    def counters(self) -> dict[str, dict]:
        """Per sensor: samples made, dropped by reason, outliers injected; a sensor with a
        second stream of samples (the DVL's water track) has its ``stream_counters`` too."""
        out = {}
        for name, sensor in self.sensors.items():
            out[name] = sensor.counters.as_dict()
            for stream, counters in getattr(sensor, "stream_counters", {}).items():
                out[stream] = counters.as_dict()
        return out

    def wall_s(self) -> dict[str, float]:
        """The sensors' time in the parts a run reports apart (the camera's ``rendering`` and
        ``detection``), seconds since the start."""
        out: dict[str, float] = {}
        for sensor in self.sensors.values():
            for part, seconds in getattr(sensor, "wall_s", {}).items():
                out[part] = out.get(part, 0.0) + seconds
        return out

    def close(self) -> None:
        """Free what sensors hold (the camera's renderer), at the end of the run."""
        for sensor in self._polled:
            close = getattr(sensor, "close", None)
            if close is not None:
                close()
