"""What every simulated sensor shares: its declaration (:class:`SensorSpec`), its own random
stream, its firing schedule, its counters, and the one read-out of MuJoCo truth the sensors use.

This module (with the sensors built on it) is the only place simulator truth flows into
samples.  Each sensor draws from its own stream, :func:`icedock.streams.stream` of its name, so
adding a sensor, or a fault with its own stream, leaves every other stream unchanged.

A sensor is one module in ``sim/`` that ends with its :class:`SensorSpec` (name, config
section, fault types, builder) and one entry in ``sensor_suite.SENSORS``; see
docs/sensors.md, "Adding a sensor".
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Generic, Literal, Protocol, Sequence, TypeVar

import numpy as np
from icedock.contracts import GRAVITY, CameraModel, Sample, TagPrior
from icedock.sim import frames
from icedock.streams import stream
from icedock.vehicle.model import cross  # written out: numpy's cross costs ~50 µs a call

if TYPE_CHECKING:
    from icedock.sim.faults import Fault, FaultSchedule

G_N = np.array([0.0, 0.0, GRAVITY])  # gravity in NED

CameraMode = Literal["render", "geometric", "off"]  # "off": no camera in the run


@dataclass
class SensorCounters:
    """Per-sensor figures for the run summary."""

    samples: int = 0  # made by the simulated sensor
    dropped: Counter = field(default_factory=Counter)  # reason → count
    outliers: int = 0

    def as_dict(self) -> dict:
        """The counters as plain data, for the run summary's JSON."""
        return {"samples": self.samples, "dropped": dict(self.dropped), "outliers": self.outliers}


class Schedule:
    """Fires at ``phase + k / rate``, k = 1, 2, …; a sensor samples at the first poll at or after
    that time.  (No sample at t = 0: before the first step MuJoCo's accelerations are those of
    a body without its hydrodynamics.)

    Due times are computed from k (not accumulated), so they do not drift; with a 2 ms physics
    step and rates dividing 500 Hz the samples land exactly on steps.
    """

    EPS = 1e-9  # s, against float round-off of k / rate

    def __init__(self, rate_hz: float, phase_s: float = 0.0):
        self.period = 1.0 / rate_hz
        self.phase = phase_s
        self.next_time = phase_s + self.period

    def due(self, t: float) -> bool:
        """Whether the sensor samples at this poll (once at most); moves the due time on if so."""
        if t + self.EPS < self.next_time:  # the fast path, taken by almost every poll
            return False
        # skip instants missed by a coarse poll: one sample per poll, at the poll's time
        k = np.floor((t + self.EPS - self.phase) / self.period) + 1
        self.next_time = self.phase + k * self.period
        return True


class _RatedConfig(Protocol):
    @property
    def rate_hz(self) -> float: ...


C = TypeVar("C", bound=_RatedConfig)


class PolledSensor(Protocol):
    """What the suite drives: after every physics step, ``poll`` hands back the samples made
    at the simulator's time ``t`` (``truth()`` reads the truth of this step, once for all
    sensors, only if one needs it); the counters go into the run summary."""

    NAME: str

    @property
    def counters(self) -> SensorCounters: ...

    def poll(self, sim: Any, t: float, truth: Callable[[], Truth]) -> Sequence[Sample]: ...


class ScheduledSensor(Generic[C]):
    """A sensor that samples at its config's ``rate_hz``: its config, a :class:`Schedule` and its
    :class:`SensorCounters`.  Subclasses add ``NAME`` (their stream's name) and
    ``measure(data, truth) -> Sample | None`` (None: lost on the way, counted by the sensor);
    one that makes more than one sample at an instant overrides :meth:`samples`."""

    NAME: str

    def __init__(self, config: C):
        self.config = config
        self.schedule = Schedule(config.rate_hz)
        self.counters = SensorCounters()

    def measure(self, data: Any, truth: Truth) -> Sample | None:
        """The sample made at ``truth.t``; each sensor's own model."""
        raise NotImplementedError

    def poll(self, sim: Any, t: float, truth: Callable[[], Truth]) -> Sequence[Sample]:
        """One sample when the schedule is due (the fast path is one float comparison)."""
        if t + Schedule.EPS < self.schedule.next_time or not self.schedule.due(t):
            return ()
        return self.samples(sim, truth())

    def samples(self, sim: Any, truth: Truth) -> Sequence[Sample]:
        """What the sensor hands on when due: its one measurement, if not lost."""
        sample = self.measure(sim.data, truth)
        return () if sample is None else (sample,)


@dataclass(frozen=True)
class SensorSetup:
    """What the run tells a sensor's builder: the simulator, the run's seed and fault schedule,
    and the facts of the world some sensors need (each ``None`` or empty when the world has no
    such thing, and then the sensors that need it are left out)."""

    sim: Any  # icedock.sim.simulator.Simulator
    seed: int
    faults: FaultSchedule
    camera_mode: CameraMode = "geometric"
    camera_model: CameraModel = CameraModel()
    # the tags' *true* poses (the geometric camera's world); None: not given, () a world without
    tags: Sequence[TagPrior] | None = None
    usbl_base: Any = None  # icedock.sim.usbl.UsblBase: the base transceiver (None: no USBL)
    dvl_alignment: np.ndarray | None = None  # C from the DVL head to b as mounted (None: exact)
    dvl_lever_error: np.ndarray | None = None  # the head's place off the nominal, m in b
    water_density: float = 1000.0  # kg/m³
    atmospheric_pressure: float = 101325.0  # Pa
    dock_switch_threshold: float | None = None  # N: the end-stop switch's closing force

    def rng(self, name: str) -> np.random.Generator:
        """The sensor's own noise stream (:func:`icedock.streams.stream` of its name)."""
        return stream(self.seed, name)


@dataclass(frozen=True)
class SensorSpec(Generic[C]):
    """A sensor declared once: its name (the config section, the summary's key, its stream's
    name), its config dataclass, the sample type it hands the vehicle (``core/contracts.py``;
    the estimator's :data:`~icedock.estimation.service.AIDING` or a vehicle feed reads it), the
    fault types that act on it, and how it is built for a run (``build(config, setup)``; None
    leaves it out of this run, e.g. USBL with no base)."""

    name: str
    config: type[C]
    sample: type[Sample]
    build: Callable[[C, SensorSetup], PolledSensor | None]
    faults: tuple[type[Fault], ...] = ()


@dataclass(frozen=True)
class Truth:
    """The vehicle's true motion at one instant, in icedock frames (NED, FRD at CO)."""

    t: float
    position: np.ndarray  # p_b^n, m
    c_b_n: np.ndarray  # C_b^n
    velocity_b: np.ndarray  # m/s, over ground, in b
    omega_b: np.ndarray  # rad/s, in b
    accel_n: np.ndarray  # m/s², inertial acceleration of CO, in n
    alpha_b: np.ndarray  # rad/s², angular acceleration, in b

    def point_position(self, r_b) -> np.ndarray:
        """Position in n of the body point ``r_b`` (FRD lever arm from CO)."""
        return self.position + self.c_b_n @ np.asarray(r_b, float)

    def point_velocity_b(self, r_b) -> np.ndarray:
        """Velocity over ground, in b, of the body point ``r_b``: v + ω × r."""
        return self.velocity_b + cross(self.omega_b, np.asarray(r_b, float))

    def specific_force_b(self, r_b) -> np.ndarray:
        """What an ideal accelerometer at ``r_b`` measures: f_b = C_n^b (a_n − g_n), with the
        lever-arm terms α × r + ω × (ω × r) added to CO's acceleration."""
        r = np.asarray(r_b, float)
        a_b = (
            self.c_b_n.T @ self.accel_n
            + cross(self.alpha_b, r)
            + cross(self.omega_b, cross(self.omega_b, r))
        )
        return a_b - self.c_b_n.T @ G_N


def read_truth(sim) -> Truth:
    """Truth from a :class:`icedock.sim.simulator.Simulator`.

    Accelerations are MuJoCo's ``qacc`` of the last step (the free joint's linear part is the
    world-frame acceleration of the body origin CO, its angular part is body-frame), so they lag
    the velocities by at most one 2 ms physics step.
    """
    h, d = sim.hydro, sim.data
    st = h.state(d)
    qacc = d.qacc[h.dof : h.dof + 6]
    return Truth(
        t=float(d.time),
        position=st.position,
        c_b_n=st.c_b_n,
        velocity_b=st.nu[:3],
        omega_b=st.nu[3:],
        accel_n=frames.mj_to_ned(qacc[:3]),
        alpha_b=frames.flu_to_frd(qacc[3:]),
    )
