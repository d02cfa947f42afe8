"""The fault spec: one YAML list of typed faults, used by the sensors, the world and the scenario.

Each entry has a ``type``, an optional window ``start_s`` / ``end_s`` (s of simulation time;
open-ended when ``end_s`` is absent) and its own fields::

    - {type: dvl_outlier, rate_hz: 0.05, magnitude_mps: 0.5, start_s: 60}
    - {type: thruster_failure, thruster: surge_port, mode: stuck_at, value: 0.3, start_s: 120}

Parsing reuses :mod:`icedock.config`, so an unknown type (with a did-you-mean), an unknown or
missing field and a value of the wrong type or out of range are each reported with file, line
and column, all problems of a file at once.

Where each fault acts:

* sensor-side (inside the sensors, :mod:`icedock.sim.sensor_suite`): ``dvl_outlier``,
  ``dvl_dropout``, ``pressure_drift``, ``usbl_outlier``, ``usbl_dropout``,
  ``sound_speed_error``, ``marker_occlusion``, ``gyro_bias_step``, ``turbidity``;
* world-side (:class:`WorldFaults`, on the :class:`~icedock.sim.simulator.Simulator`):
  ``current``, ``thruster_failure``, ``snag``;
* what the vehicle is told (:func:`faulted_tag_priors`, :func:`faulted_dock_pose`):
  ``tag_calibration_error``, ``dock_calibration_error`` — the world stays true, the calibrated
  values handed to the vehicle are off.  They hold for the whole run (no window).

Faults are seeded: fault number i draws from its own stream ``stream(seed, "fault<i>:<type>")``,
so adding a fault changes neither the sensors' noise nor the other faults' draws.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Sequence, TypeVar

import numpy as np
from icedock.config import Ranged, Source, build, did_you_mean, parse_yaml, read_yaml, shown
from icedock.contracts import TagPrior
from icedock.sim.currents import CURRENT_RANGE
from icedock.streams import stream
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:
    from icedock.sim.scenario import Scenario
    from icedock.vehicle.params import VehicleParams

ALL = "all"


def _tag_ids_problem(value: Any) -> str | None:
    """Why ``value`` is not ``all`` or a list of tag ids (None when it is fine)."""
    if value == ALL:
        return None
    if isinstance(value, (list, tuple)) and all(
        isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in value
    ):  # an empty list would be a fault that does nothing: a slip, not a test
        if len(set(value)) != len(value):
            return f"tag ids listed twice: {shown(value)}"
        return None if value else "an empty list of tag ids names no tag (all of them: 'all')"
    return f"expected 'all' or a list of tag ids (integers ≥ 0), got {shown(value)}"


def _tag_ids_field() -> Any:
    return field(default=ALL, metadata={"tag_ids": True, "shown": "'all' | list[int]"})


# --------------------------------------------------------------------------- fault types
@dataclass(frozen=True, kw_only=True)
class Fault(Ranged):
    """A fault's window, common to all types: active for start_s ≤ t < end_s."""

    start_s: float = field(default=0.0, metadata={"min": 0.0, "unit": "s"})
    end_s: float | None = field(default=None, metadata={"min": 0.0, "unit": "s"})
    WINDOWED: ClassVar[bool] = True
    if TYPE_CHECKING:
        # each fault type declares its own ``type`` field (a Literal with its name as default);
        # declared here for the type checker only, so Fault itself gets no dataclass field
        type: str

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s ({self.end_s}) must be after start_s ({self.start_s})")
        if not self.WINDOWED and (self.start_s != 0.0 or self.end_s is not None):
            raise ValueError(
                f"{self.type} is a calibration error: it holds for the whole run (no start_s/end_s)"
            )
        for f in dataclasses.fields(self):
            if f.metadata.get("tag_ids"):
                value = getattr(self, f.name)
                problem = _tag_ids_problem(value)
                if problem:
                    raise ValueError(f"{f.name}: {problem}")
                object.__setattr__(self, f.name, ALL if value == ALL else tuple(sorted(value)))

    def active(self, t: float) -> bool:
        """Is ``t`` inside the window, start_s ≤ t < end_s?"""
        return self.start_s <= t and (self.end_s is None or t < self.end_s)

    def covers(self, tag_id: int) -> bool:
        """For faults with ``ids``: does it apply to tag ``tag_id``?"""
        ids = getattr(self, "ids")
        return ids == ALL or tag_id in ids


@dataclass(frozen=True, kw_only=True)
class DvlOutlier(Fault):
    """Reverberation-like velocity jumps: each ping is an outlier with probability
    rate_hz / ping rate."""

    type: Literal["dvl_outlier"] = "dvl_outlier"
    # bounds: beyond them a number is a typo, not a fault (a DVL pings at most 8 Hz and
    # measures a few m/s; the same reasoning bounds every field below)
    rate_hz: float = field(metadata={"min": 0.0, "max": 100.0, "unit": "Hz"})
    magnitude_mps: float = field(metadata={"min": 0.0, "max": 100.0, "unit": "m/s"})


@dataclass(frozen=True, kw_only=True)
class DvlDropout(Fault):
    """No beam returns: every sample reports no bottom lock."""

    type: Literal["dvl_dropout"] = "dvl_dropout"


@dataclass(frozen=True, kw_only=True)
class PressureDrift(Fault):
    """Atmospheric pressure changes at this rate during the window and keeps its value after."""

    type: Literal["pressure_drift"] = "pressure_drift"
    rate_hpa_per_h: float = field(metadata={"min": -1000.0, "max": 1000.0, "unit": "hPa/h"})


@dataclass(frozen=True, kw_only=True)
class UsblOutlier(Fault):
    """Each fix is displaced horizontally by magnitude_m (random direction) with this
    probability."""

    type: Literal["usbl_outlier"] = "usbl_outlier"
    probability: float = field(metadata={"min": 0.0, "max": 1.0})
    magnitude_m: float = field(metadata={"min": 0.0, "max": 10000.0, "unit": "m"})


@dataclass(frozen=True, kw_only=True)
class UsblDropout(Fault):
    """The base station computes no fix (nothing is sent to the vehicle)."""

    type: Literal["usbl_dropout"] = "usbl_dropout"


@dataclass(frozen=True, kw_only=True)
class SoundSpeedError(Fault):
    """The base station converts travel times to ranges with a sound speed off by ``mps``."""

    type: Literal["sound_speed_error"] = "sound_speed_error"
    # a third of the speed of sound either way: far beyond a survey's error, short of none
    mps: float = field(metadata={"min": -500.0, "max": 500.0, "unit": "m/s"})


@dataclass(frozen=True, kw_only=True)
class MarkerOcclusion(Fault):
    """Detections of these tags are withheld (the paper's artificial marker occlusion)."""

    type: Literal["marker_occlusion"] = "marker_occlusion"
    ids: Any = _tag_ids_field()


@dataclass(frozen=True, kw_only=True)
class TagCalibrationError(Fault):
    """The calibrated pose of each listed tag is off by position_m (random direction) and angle_deg
    (random axis); the tags in the world stay where they are."""

    type: Literal["tag_calibration_error"] = "tag_calibration_error"
    position_m: float = field(default=0.0, metadata={"min": 0.0, "max": 100.0, "unit": "m"})
    angle_deg: float = field(default=0.0, metadata={"min": 0.0, "max": 180.0, "unit": "deg"})
    ids: Any = _tag_ids_field()
    WINDOWED: ClassVar[bool] = False


@dataclass(frozen=True, kw_only=True)
class DockCalibrationError(Fault):
    """The dock pose the vehicle is given is off by these, in the dock frame (y lateral, z down)."""

    type: Literal["dock_calibration_error"] = "dock_calibration_error"
    lateral_m: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0, "unit": "m"})
    vertical_m: float = field(default=0.0, metadata={"min": -100.0, "max": 100.0, "unit": "m"})
    yaw_deg: float = field(default=0.0, metadata={"min": -180.0, "max": 180.0, "unit": "deg"})
    WINDOWED: ClassVar[bool] = False


@dataclass(frozen=True, kw_only=True)
class GyroBiasStep(Fault):
    """A step in one gyro axis's bias (e.g. a FOG's bias jump after a shock or temperature
    change)."""

    type: Literal["gyro_bias_step"] = "gyro_bias_step"
    # up to 10 °/s: ten times the worst MEMS turn-on bias
    deg_per_h: float = field(metadata={"min": -36000.0, "max": 36000.0, "unit": "deg/h"})
    axis: Literal["x", "y", "z"] = "z"


@dataclass(frozen=True, kw_only=True)
class Turbidity(Fault):
    """The water's visibility distance (2 % contrast range) during the window."""

    type: Literal["turbidity"] = "turbidity"
    visibility_m: float = field(metadata={"min": 0.01, "max": 10000.0, "unit": "m"})


@dataclass(frozen=True, kw_only=True)
class Current(Fault):
    """A water current (NED, m/s) added to the scenario's during the window."""

    type: Literal["current"] = "current"
    velocity_mps: tuple[float, float, float] = field(metadata=CURRENT_RANGE)


@dataclass(frozen=True, kw_only=True)
class ThrusterFailure(Fault):
    """``dead``: the thruster produces no thrust; ``stuck_at``: its command is held at ``value``."""

    type: Literal["thruster_failure"] = "thruster_failure"
    thruster: str
    mode: Literal["dead", "stuck_at"]
    value: float | None = field(default=None, metadata={"min": -1.0, "max": 1.0})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mode == "stuck_at" and self.value is None:
            raise ValueError("stuck_at needs the value its command is held at (-1 to 1)")
        if self.mode == "dead" and self.value is not None:
            raise ValueError("a dead thruster has no value (stuck_at holds one)")


@dataclass(frozen=True, kw_only=True)
class Snag(Fault):
    """The cone's arms (geoms ``dock_arm_*``) get this sliding friction coefficient: the vehicle
    catches."""

    type: Literal["snag"] = "snag"
    friction: float = field(default=1.5, metadata={"min": 0.0, "max": 10.0})


FAULT_TYPES: dict[str, type[Fault]] = {
    f.default: cls
    for cls in (
        DvlOutlier, DvlDropout, PressureDrift, UsblOutlier, UsblDropout, SoundSpeedError,
        MarkerOcclusion, TagCalibrationError, DockCalibrationError, GyroBiasStep, Turbidity,
        Current, ThrusterFailure, Snag,
    )
    for f in dataclasses.fields(cls)
    if f.name == "type" and isinstance(f.default, str)  # every type's default is its name
}  # fmt: skip

F = TypeVar("F", bound=Fault)


# --------------------------------------------------------------------------- parsing
@dataclass(frozen=True)
class FaultTargets:
    """What a fault may name in this run: the vehicle's thrusters and the scenario's tags.  Given
    to the parser, a fault naming another is an error at its line, not a failed build."""

    thrusters: tuple[str, ...]
    tag_ids: tuple[int, ...] | None  # None: the run's scenario is not known (tags unchecked)

    @classmethod
    def of(cls, scenario: Scenario | None, vehicle: VehicleParams) -> FaultTargets:
        tags = None if scenario is None else tuple(t.id for t in scenario.tags)
        return cls(tuple(t.name for t in vehicle.thrusters), tags)

    def problems(self, fault: Fault) -> list[tuple[str, str]]:
        """(field, message) for each name in ``fault`` that is not here."""
        out = []
        if isinstance(fault, ThrusterFailure) and fault.thruster not in self.thrusters:
            out.append(
                (
                    "thruster",
                    f"no thruster {fault.thruster!r}"
                    + did_you_mean(fault.thruster, self.thrusters)
                    + f"; the vehicle's: {', '.join(self.thrusters)}",
                )
            )
        known = self.tag_ids
        for f in dataclasses.fields(fault):
            ids = getattr(fault, f.name)
            if known is None or not f.metadata.get("tag_ids") or ids == ALL:
                continue
            unknown = sorted(set(ids) - set(known))
            if unknown:
                out.append(
                    (
                        f.name,
                        f"no tag {', '.join(map(str, unknown))} in the scenario; its tags: "
                        + (", ".join(map(str, sorted(known))) or "none"),
                    )
                )
        return out


def parse_faults(
    node: Any,
    src: Source,
    targets: FaultTargets | None = None,
    label: str = "faults",
    written_at: tuple[Any, Any] = (None, None),
) -> tuple[Fault, ...]:
    """Faults from a YAML node (a list, or a mapping with a ``faults`` list); problems go to
    ``src``, among them names that ``targets`` does not hold.  ``label`` names the list in
    messages (a campaign's ``cases[2].faults``); ``written_at``, (mapping, key), is where a
    node without a position of its own (a number) is written."""
    if isinstance(node, dict) and "faults" in node:
        for key in node:  # the faults and nothing else: a 'fault:' beside them is a typo
            if key != "faults":
                src.error(node, key, f"unknown top-level key '{key}': a fault file holds 'faults:'")
        node, written_at = node["faults"], (node, "faults")
    if node is None:
        return ()
    if not isinstance(node, list):
        got = "a mapping" if isinstance(node, dict) else shown(node)
        at = (node, None) if isinstance(node, dict) or written_at[0] is None else written_at
        src.error(at[0], at[1], f"{label}: expected a list of faults (- type: ...), got {got}")
        return ()
    faults: list[tuple[Fault, int]] = []  # with each one's index in the list
    for i, entry in enumerate(node):
        if not isinstance(entry, dict):
            src.error(
                node, i, f"{label}[{i}]: expected a mapping with a 'type', got {shown(entry)}"
            )
            continue
        kind = entry.get("type")
        if kind is None:
            src.error(
                entry, None, f"{label}[{i}]: missing 'type' (one of {', '.join(FAULT_TYPES)})"
            )
            continue
        cls = FAULT_TYPES.get(kind) if isinstance(kind, str) else None
        if cls is None:
            src.error(
                entry,
                "type",
                f"{label}[{i}]: unknown fault type {shown(kind)}"
                + (did_you_mean(kind, FAULT_TYPES) if isinstance(kind, str) else ""),
            )
            continue
        bad = [
            f.name
            for f in dataclasses.fields(cls)
            if f.metadata.get("tag_ids") and f.name in entry and _tag_ids_problem(entry[f.name])
        ]
        for name in bad:
            src.error(entry, name, f"{label}[{i}].{name}: {_tag_ids_problem(entry[name])}")
        checked = entry
        if bad:  # report the rest of the entry without repeating the ids problem
            checked = entry.copy()
            for name in bad:
                del checked[name]
        fault = build(cls, checked, src, f"{label}[{i}]({kind})")
        if not isinstance(fault, Fault) or bad:
            continue
        missing = targets.problems(fault) if targets is not None else []
        for name, message in missing:
            src.error(entry, name, f"{label}[{i}].{name}: {message}")
        if isinstance(fault, ThrusterFailure) and (clash := _clash(fault, faults)) is not None:
            # both would command it at once: the later in the file won
            src.error(
                entry,
                "thruster",
                f"{label}[{i}].thruster: {fault.thruster!r} already fails then, in "
                f"{label}[{clash}]: one failure of a thruster at a time",
            )
        elif not missing:
            faults.append((fault, i))
    return tuple(f for f, _ in faults)


def _clash(fault: ThrusterFailure, earlier: list[tuple[Fault, int]]) -> int | None:
    """The list index of an earlier failure of the same thruster whose window overlaps
    ``fault``'s, or None."""
    end = math.inf if fault.end_s is None else fault.end_s
    for other, i in earlier:
        if isinstance(other, ThrusterFailure) and other.thruster == fault.thruster:
            other_end = math.inf if other.end_s is None else other.end_s
            if fault.start_s < other_end and other.start_s < end:
                return i
    return None


def load_faults(path: str | Path, targets: FaultTargets | None = None) -> tuple[Fault, ...]:
    """Read a fault file; raises :class:`InputError` naming file, line and column."""
    src = Source(str(path))
    faults = parse_faults(read_yaml(path), src, targets)
    src.raise_if_any()
    return faults


def load_faults_text(text: str, name: str = "<faults>") -> tuple[Fault, ...]:
    """As :func:`load_faults`, from a string."""
    src = Source(name)
    faults = parse_faults(parse_yaml(text, name), src)
    src.raise_if_any()
    return faults


# --------------------------------------------------------------------------- schedule
class FaultSchedule:
    """A run's faults with their seeded random streams; what each component asks of them."""

    def __init__(self, faults: Sequence[Fault] = (), seed: int = 0):
        self.faults = tuple(faults)
        self.seed = int(seed)
        # each fault's stream named by its type and its place among the faults of that type,
        # not in the whole list: adding a fault of another type changes no other's draws
        seen: Counter[str] = Counter()
        self._rngs = {}
        for f in self.faults:
            self._rngs[id(f)] = stream(seed, f"fault{seen[f.type]}:{f.type}")
            seen[f.type] += 1

    def of(self, kind: type[F]) -> tuple[F, ...]:
        """The faults of ``kind`` whatever their window (set-up, calibration errors)."""
        return tuple(f for f in self.faults if isinstance(f, kind))

    def active(self, kind: type[F], t: float) -> tuple[F, ...]:
        """The faults of ``kind`` whose window contains ``t``."""
        return tuple(f for f in self.faults if isinstance(f, kind) and f.active(t))

    def rng(self, fault: Fault) -> np.random.Generator:
        """The fault's own random stream (outlier draws, calibration-error directions)."""
        return self._rngs[id(fault)]

    def transitions(self, kinds: tuple[type[Fault], ...]) -> list[float]:
        """Sorted times at which a fault of ``kinds`` starts or ends."""
        times = {f.start_s for f in self.faults if isinstance(f, kinds)}
        times |= {f.end_s for f in self.faults if isinstance(f, kinds) and f.end_s is not None}
        return sorted(times)


# --------------------------------------------------------------------------- world-side faults
DOCK_ARM_PREFIX = "dock_arm_"


class WorldFaults:
    """Applies ``current``, ``thruster_failure`` and ``snag`` to a Simulator as their windows open
    and close.

    The runtime calls :meth:`update` after every physics step (a float comparison until the next
    transition) and passes every thruster command through :meth:`apply_thruster_faults`
    (``sim.command(world.apply_thruster_faults(u, sim.time))``), which holds stuck thrusters.
    A dead thruster has its MuJoCo gain set to 0, so it makes no thrust whatever it is told.
    """

    KINDS = (Current, ThrusterFailure, Snag)

    def __init__(self, sim, schedule: FaultSchedule):
        self.schedule = schedule
        model = sim.model
        names = [t.name for t in sim.truth_params.thrusters]
        targets = FaultTargets(tuple(names), ())  # checked at load; again for one built in code
        for f in schedule.of(ThrusterFailure):
            for _, message in targets.problems(f):
                raise ValueError(f"thruster_failure: {message}")
        self._thruster_index = {n: i for i, n in enumerate(names)}
        self._actuators = sim.hydro.actuators
        self._base_gain = model.actuator_gainprm[self._actuators, 0].copy()
        self._base_current = np.array(sim.hydro.current_ned, float)
        geom_names = [model.geom(i).name for i in range(model.ngeom)]
        self._arms = np.array(
            [i for i, n in enumerate(geom_names) if n.startswith(DOCK_ARM_PREFIX)], dtype=int
        )
        if schedule.of(Snag) and not len(self._arms):
            raise ValueError(f"snag: the world has no geoms named {DOCK_ARM_PREFIX}* (no dock)")
        self._base_friction = model.geom_friction[self._arms, 0].copy()
        self._times = schedule.transitions(self.KINDS)
        self._next = self._times[0] if self._times else np.inf

    def update(self, sim) -> None:
        """Set current, thruster gains and arm friction for the faults active at ``sim.time``
        (only at a transition; otherwise one comparison)."""
        t = sim.time
        if t < self._next:
            return
        later = [x for x in self._times if x > t]
        self._next = later[0] if later else np.inf
        current = self._base_current + sum(
            (np.asarray(f.velocity_mps, float) for f in self.schedule.active(Current, t)),
            np.zeros(3),
        )
        sim.set_current(current)
        gain = self._base_gain.copy()
        for f in self.schedule.active(ThrusterFailure, t):
            if f.mode == "dead":
                gain[self._thruster_index[f.thruster]] = 0.0
        sim.model.actuator_gainprm[self._actuators, 0] = gain
        snags = self.schedule.active(Snag, t)
        friction = max(f.friction for f in snags) if snags else None
        sim.model.geom_friction[self._arms, 0] = (
            self._base_friction if friction is None else friction
        )

    def apply_thruster_faults(self, u: np.ndarray, t: float) -> np.ndarray:
        """The commands the thrusters actually get: stuck ones hold their ``value``."""
        stuck = [f for f in self.schedule.active(ThrusterFailure, t) if f.mode == "stuck_at"]
        if not stuck:
            return u
        u = np.array(u, dtype=float)
        for f in stuck:
            u[self._thruster_index[f.thruster]] = f.value  # stuck_at has one (__post_init__)
        return u


# --------------------------------------------------------------------- what the vehicle is told
def faulted_tag_priors(priors: Sequence[TagPrior], schedule: FaultSchedule) -> list[TagPrior]:
    """The calibrated tag poses handed to the vehicle, with ``tag_calibration_error`` applied.

    Each affected tag's position moves by ``position_m`` along a random direction and its
    orientation turns by ``angle_deg`` about a random axis of the tag frame, drawn from the
    fault's stream in the order of ``priors``.  The calibration covariance is left as it was:
    the vehicle does not know its calibration is off.
    """
    out = list(priors)
    for fault in schedule.of(TagCalibrationError):
        rng = schedule.rng(fault)
        for k, prior in enumerate(out):
            if not fault.covers(prior.tag_id):
                continue
            direction, axis = rng.standard_normal(3), rng.standard_normal(3)
            direction, axis = direction / np.linalg.norm(direction), axis / np.linalg.norm(axis)
            turn = Rotation.from_rotvec(np.deg2rad(fault.angle_deg) * axis).as_matrix()
            out[k] = dataclasses.replace(
                prior,
                position=prior.position + fault.position_m * direction,
                c_m_n=prior.c_m_n @ turn,
            )
    return out


def faulted_dock_pose(
    position_n: np.ndarray, c_d_n: np.ndarray, schedule: FaultSchedule
) -> tuple[np.ndarray, np.ndarray]:
    """The dock pose (p_d^n, C_d^n) handed to the vehicle, with ``dock_calibration_error`` applied:
    shifted by (0, lateral_m, vertical_m) in the dock frame and turned by yaw_deg about its z."""
    p, c = np.asarray(position_n, float), np.asarray(c_d_n, float)
    for fault in schedule.of(DockCalibrationError):
        p = p + c @ np.array([0.0, fault.lateral_m, fault.vertical_m])
        c = c @ Rotation.from_euler("z", np.deg2rad(fault.yaw_deg)).as_matrix()
    return p, c
