"""Scenarios: the basin, the dock, the tag layout and its calibration, the start, the current.

A scenario file (YAML, ``sim/scenarios/*.yaml``) says what the world *is meant* to be.  The
calibrated tag poses (what the vehicle is told) follow from the dock pose and the layout; the
true poses (what the simulator places) differ from them by a seeded draw from the calibration
uncertainty, as after a real calibration.  Likewise the start pose and the current vary with
the seed within the scenario's bounds.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
from icedock import config
from icedock.config import Ranged
from icedock.contracts import DockPose, OperatingArea, TagPrior, euler_to_matrix
from icedock.sim.currents import CURRENT_RANGE
from icedock.sim.dock import tube_radius
from icedock.sim.sensor_suite import SensorsConfig
from icedock.vehicle.params import load_params
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

# Tag frame in the dock frame for a tag facing out of the dock (towards an approaching
# vehicle): tag z = dock x, tag y (up) = −dock z, tag x (right, as the viewer sees it) = −dock y.
# a start's jitter box: ± the position jitter across, half of it in depth
JITTER_AXES = np.array([1.0, 1.0, 0.5])
C_TAG_IN_DOCK = np.column_stack([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Basin(Ranged):
    """A box of water, NED origin at the centre of the surface."""

    length: float = field(default=20.0, metadata={"min": 2.0, "unit": "m"})  # along north
    width: float = field(default=20.0, metadata={"min": 2.0, "unit": "m"})  # along east
    depth: float = field(default=8.0, metadata={"min": 1.0, "unit": "m"})
    water_density: float = field(
        default=1000.0, metadata={"min": 900.0, "max": 1100.0, "unit": "kg/m^3"}
    )
    atmospheric_pressure: float = field(default=101325.0, metadata={"min": 0.0, "unit": "Pa"})


@dataclass(frozen=True)
class Trough(Ranged):
    """A deep part of a lake: the depth falls to ``depth_m`` at ``centre`` (north, east), as a
    Gaussian of 1σ ``radius_m``."""

    centre: tuple[float, float] = (0.0, 0.0)
    radius_m: float = field(default=40.0, metadata={"min": 1.0, "unit": "m"})
    depth_m: float = field(default=95.0, metadata={"min": 0.0, "unit": "m"})


# the bottom's samples (MuJoCo's heightfield): 10⁶ make a dry run of 6 s and 360 MB; a 3 km
# lake at 0.5 m cells (3.6·10⁷) took 83 s and 3.7 GB for one, ±1000 km asked numpy for 116 TiB
MAX_LAKE_CELLS = 1_000_000


@dataclass(frozen=True)
class Lake(Ranged):
    """An ice-covered lake instead of the basin's box (``sim/lake.py``): a heightfield bottom
    over ``north_m`` × ``east_m`` (NED origin: the water line in the hole), an ice sheet with one
    square hole.  The bottom's shape is the lake's (``terrain_seed``), the same on every run."""

    north_m: tuple[float, float] = (-100.0, 300.0)
    east_m: tuple[float, float] = (-150.0, 150.0)
    cell_m: float = field(default=4.0, metadata={"min": 0.5, "unit": "m"})
    depth_m: float = field(default=20.0, metadata={"min": 1.0, "unit": "m"})  # mean
    relief_m: float = field(default=4.0, metadata={"min": 0.0, "unit": "m"})  # its 1σ
    min_depth_m: float = field(default=8.0, metadata={"min": 1.0, "unit": "m"})
    terrain_seed: int = field(default=1, metadata={"min": 0})  # numpy's seeds are ≥ 0
    trough: Trough = Trough()
    ice_thickness_m: float = field(default=0.6, metadata={"min": 0.0, "unit": "m"})
    hole_centre: tuple[float, float] = (0.0, 0.0)
    hole_size_m: float = field(default=4.0, metadata={"min": 0.5, "unit": "m"})

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, (lo, hi) in (("north_m", self.north_m), ("east_m", self.east_m)):
            if not lo < hi:
                raise ValueError(
                    f"{name}: [{lo:g}, {hi:g}] is no extent: give [from, to], from < to"
                )
        # the heightfield needs two samples along each axis (MuJoCo refuses fewer)
        extent = min(self.north_m[1] - self.north_m[0], self.east_m[1] - self.east_m[0])
        if self.cell_m > extent:
            raise ValueError(f"cell_m: {self.cell_m:g} m is wider than the lake ({extent:g} m)")
        area = (self.north_m[1] - self.north_m[0]) * (self.east_m[1] - self.east_m[0])
        if area / self.cell_m**2 > MAX_LAKE_CELLS:
            raise ValueError(
                f"cell_m: {self.cell_m:g} m cells over {area / 1e6:.3g} km² are "
                f"{area / self.cell_m**2:.3g} samples, beyond the {MAX_LAKE_CELLS:.0e} a run "
                f"builds in seconds: give cells of {np.sqrt(area / MAX_LAKE_CELLS):.3g} m or more"
            )
        # the ice is four sheets around the hole: a hole beyond the shores leaves none there
        h = self.hole_size_m / 2.0
        for name, c, (lo, hi) in zip(
            ("north", "east"), self.hole_centre, (self.north_m, self.east_m)
        ):
            if not (lo < c - h and c + h < hi):
                raise ValueError(
                    f"hole_centre: the {self.hole_size_m:g} m hole at {name} {c:g} m is not inside"
                    f" the lake's {lo:g} to {hi:g} m"
                )


@functools.cache
def nominal_hull_radius() -> float:
    """The radius of the hull the dock is built around (the packaged vehicle's), m."""
    return load_params().diameter / 2.0


FUNNEL_MOUTH_PER_HULL = 3.5  # the widest funnel mouth, in hull diameters


@dataclass(frozen=True)
class Dock(Ranged):
    """The docking station; dimensions documented in docs/basin.md.

    ``position`` is the docking goal (the nose when docked) in NED; ``yaw_deg`` the heading of
    the dock's x axis (pointing out of the dock).
    """

    position: tuple[float, float, float] = (8.8, 0.0, 2.5)
    yaw_deg: float = field(default=180.0, metadata={"min": -360.0, "max": 360.0, "unit": "deg"})
    entrance_diameter: float = field(default=0.95, metadata={"min": 0.3, "unit": "m"})
    radial_clearance: float = field(default=0.03, metadata={"min": 0.005, "unit": "m"})
    tube_length: float = field(default=1.0, metadata={"min": 0.2, "unit": "m"})
    funnel_length: float = field(default=0.8, metadata={"min": 0.2, "unit": "m"})
    arms: int = field(default=16, metadata={"min": 6, "max": 64})
    arm_radius: float = field(default=0.02, metadata={"min": 0.005, "unit": "m"})
    tube_rods: int = field(default=12, metadata={"min": 6, "max": 64})
    rod_radius: float = field(default=0.015, metadata={"min": 0.005, "unit": "m"})
    arm_friction: float = field(default=0.3, metadata={"min": 0.0, "max": 2.0})
    switch_threshold: float = field(default=2.0, metadata={"min": 0.0, "unit": "N"})

    def __post_init__(self) -> None:
        super().__post_init__()
        # the funnel's arms run from the mouth in to the tube's rods: a mouth no wider than the
        # tube turns them outwards, and no vehicle is ever guided in
        tube = tube_radius(self, nominal_hull_radius())
        if self.entrance_diameter <= 2.0 * tube:
            raise ValueError(
                f"entrance_diameter: {self.entrance_diameter:g} m is no funnel: the tube behind"
                f" it is {2.0 * tube:g} m across its rods' axes (the vehicle's"
                f" {2.0 * nominal_hull_radius():g} m hull, {self.radial_clearance:g} m clearance,"
                f" {self.rod_radius:g} m rods)"
            )
        # and at most 3.5 hull diameters across (issue 3's funnel; 0.98 m for this hull)
        widest = FUNNEL_MOUTH_PER_HULL * 2.0 * nominal_hull_radius()
        if self.entrance_diameter > widest + 1e-9:
            raise ValueError(
                f"entrance_diameter: {self.entrance_diameter:g} m is wider than"
                f" {FUNNEL_MOUTH_PER_HULL:g} x the vehicle's {2.0 * nominal_hull_radius():g} m"
                f" hull ({widest:.3g} m)"
            )

    @property
    def c_d_n(self) -> np.ndarray:
        """C_d^n: dock frame → NED."""
        return euler_to_matrix(0.0, 0.0, np.deg2rad(self.yaw_deg))

    def to_nav(self, p_d) -> np.ndarray:
        """NED position, m, of the point ``p_d`` given in the dock frame."""
        return np.asarray(self.position) + self.c_d_n @ np.asarray(p_d, dtype=float)

    @property
    def docked_heading(self) -> float:
        """Vehicle yaw when docked (rad): facing into the dock."""
        return float(np.deg2rad(self.yaw_deg) + np.pi)


@dataclass(frozen=True)
class TagSpec(Ranged):
    """One tag of the dock's layout: its 36h11 id, size and pose on the dock, and — if its own
    differs from the scenario's ``calibration`` — the 1σ of its calibration."""

    id: int = field(metadata={"min": 0, "max": 586})
    size: float = field(metadata={"min": 0.01, "unit": "m"})  # side of the black square
    position: tuple[float, float, float] = (
        0.0,
        0.0,
        0.0,
    )  # m, tag centre in the dock frame; faces out of the dock
    # roll, pitch, yaw (about the dock's x, y, z) from facing straight out of the dock
    rpy_deg: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"min": -180.0, "max": 180.0, "unit": "deg"}
    )
    sigma_position_m: float | None = field(default=None, metadata={"min": 0.0, "unit": "m"})
    sigma_angle_deg: float | None = field(default=None, metadata={"min": 0.0, "unit": "deg"})


@dataclass(frozen=True)
class MountCalibration(Ranged):
    """1σ (per axis) of one mounting's calibration: its lever arm and its orientation."""

    sigma_position_m: float = field(default=0.0, metadata={"min": 0.0, "unit": "m"})
    sigma_angle_deg: float = field(default=0.0, metadata={"min": 0.0, "unit": "deg"})


@dataclass(frozen=True)
class Calibration(Ranged):
    """1σ of what is calibrated, per axis: the tags and the dock (the paper's "calibration
    process"), the USBL transceiver's survey, and the vehicle's camera and DVL mountings.

    The tags, the dock and the transceiver are where the scenario says; what the vehicle (and
    the USBL base) is told is off by the draw.  The camera and the DVL are told at their nominal
    mountings; the real ones are off by the draw.  Either way the draw is the calibration's
    error.  Defaults: a transceiver surveyed to 5 cm and 0.1° (a CASIUS-class calibration), a
    camera mounting known to 2 mm and 0.2°, a DVL aligned to 0.2° (docs/localization_eval.md).
    """

    sigma_position_m: float = field(default=0.02, metadata={"min": 0.0, "unit": "m"})
    sigma_angle_deg: float = field(default=1.0, metadata={"min": 0.0, "unit": "deg"})
    usbl: MountCalibration = MountCalibration(0.05, 0.1)
    camera: MountCalibration = MountCalibration(0.002, 0.2)
    dvl: MountCalibration = MountCalibration(0.0, 0.2)


@dataclass(frozen=True)
class UsblTransceiver(Ranged):
    """The USBL base transceiver: where it is, in NED (None: at the docking goal), and its
    attitude (roll, pitch, yaw of its frame in NED; its x axis is its azimuth 0)."""

    position: tuple[float, float, float] | None = None
    rpy_deg: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"min": -360.0, "max": 360.0, "unit": "deg"}
    )


@dataclass(frozen=True)
class Start(Ranged):
    """The vehicle's start; each seed draws uniformly within ± the jitters.

    ``frame: dock`` gives the position in the dock frame (x out of the dock; its z is a depth
    offset from the dock's) and the yaw relative to facing the dock.  ``docked: true`` starts in
    the dock, nose on the end stop (position, yaw and jitters are then unused: the dock holds it).
    """

    position: tuple[float, float, float] = (0.0, 0.0, 1.5)
    yaw_deg: float = field(default=0.0, metadata={"min": -360.0, "max": 360.0, "unit": "deg"})
    position_jitter_m: float = field(default=0.3, metadata={"min": 0.0, "unit": "m"})
    yaw_jitter_deg: float = field(default=10.0, metadata={"min": 0.0, "unit": "deg"})
    frame: Literal["nav", "dock"] = "nav"
    docked: bool = False

    def pose(self, dock: Dock | DockPose, nose_offset: float) -> tuple[np.ndarray, float]:
        """The nominal start (CO position in NED, yaw) for a vehicle whose nose tip is
        ``nose_offset`` ahead of its CO.  ``dock``: the scenario's dock, or the
        :class:`DockPose` the vehicle is told (for what it believes a docked start to be)."""
        if self.docked:
            # a millimetre out, so the hull does not start inside the end stop's rods
            return dock.to_nav([nose_offset + 0.001, 0.0, 0.0]), dock.docked_heading
        if self.frame == "dock":
            return dock.to_nav(self.position), dock.docked_heading + float(np.deg2rad(self.yaw_deg))
        return np.asarray(self.position, float), float(np.deg2rad(self.yaw_deg))

    def jittered(self, dock: Dock, jitter: np.ndarray) -> np.ndarray:
        """The NED offset of a start jittered by ``jitter`` (in its frame's axes)."""
        return dock.c_d_n @ jitter if self.frame == "dock" else jitter

    def extremes(self, dock: Dock) -> list[tuple[np.ndarray, float]]:
        """(CO in NED, yaw) of the nominal start and of each corner of its jitter box at the
        yaw jitter's ends: where the seeds' starts reach furthest."""
        centre, yaw = self.pose(dock, 0.0)
        turn = float(np.deg2rad(self.yaw_jitter_deg))
        poses = [(centre, yaw)]
        for corner in self.corners(dock):
            poses += [(np.asarray(corner), yaw + k * turn) for k in (-1.0, 0.0, 1.0)]
        return poses

    def corners(self, dock: Dock) -> list[tuple[float, ...]]:
        """The eight corners (CO in NED) of the box the seeds' starts are drawn in."""
        centre = self.pose(dock, 0.0)[0]
        box = self.position_jitter_m * JITTER_AXES
        return [
            tuple(centre + self.jittered(dock, box * np.array(signs)))
            for signs in itertools.product((-1.0, 1.0), repeat=3)
        ]


@dataclass(frozen=True)
class Current(Ranged):
    """A water current constant in NED; each seed draws within ± the jitter per horizontal axis."""

    velocity_mps: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata=CURRENT_RANGE
    )
    jitter_mps: float = field(
        default=0.0, metadata={"min": 0.0, "max": CURRENT_RANGE["max"], "unit": "m/s"}
    )


@dataclass(frozen=True)
class Scenario:
    """A basin, its dock and tags with their calibration σ, the start poses, the current, and
    the sensors the simulated vehicle carries (``sensors``: each sensor's model, rate and
    mounting, docs/sensors.md): one scenario file (``sim/scenarios/``)."""

    name: str
    basin: Basin = Basin()  # with a lake: only its water density and air pressure count
    lake: Lake | None = None
    dock: Dock = Dock()
    tags: list[TagSpec] = field(default_factory=list)
    calibration: Calibration = Calibration()
    start: Start = Start()
    starts: dict[str, Start] = field(default_factory=dict)  # named alternatives: "basin:docked"
    current: Current = Current()
    usbl: UsblTransceiver = UsblTransceiver()
    sensors: SensorsConfig = field(default_factory=SensorsConfig)

    def __post_init__(self) -> None:
        problems = []  # all of them at once, each at its field (config.Problems)
        for j, b in enumerate(self.tags):
            first = next((i for i, a in enumerate(self.tags[:j]) if a.id == b.id), None)
            if first is not None:  # a detection names its tag by id: two tags with one id are one
                problems.append(f"tags[{j}]: id {b.id} is tags[{first}]'s already")
                continue
            # two tags whose centres are closer than half their sizes' sum cover each other (in
            # one plane, as the dock's are), and neither is seen whole
            for a in self.tags[:j]:
                gap = float(np.linalg.norm(np.subtract(a.position, b.position)))
                if gap < (a.size + b.size) / 2.0:
                    problems.append(
                        f"tags[{j}]: tag {b.id} ({b.size:g} m) is {gap:.3g} m from tag {a.id}'s"
                        f" centre ({a.size:g} m): they overlap"
                    )
                    break
        # a place outside the water builds and flies, inside a wall or under the floor
        reported = set()
        for field_name, what, p_ned in self._placed():
            outside = self.outside_water(p_ned) if field_name not in reported else None
            if outside is not None:
                reported.add(field_name)  # a start's first corner outside says enough
                # to the micrometre: a rotation leaves 1e-15 where the scenario wrote 0
                where = ", ".join(f"{round(x, 6) + 0.0:g}" for x in p_ned)
                problems.append(f"{field_name}: {what} at NED [{where}] m is outside {outside}")
        if problems:
            raise config.Problems(problems)

    def _placed(self) -> list[tuple[str, str, tuple[float, ...]]]:
        """(field, what, NED position) of everything the scenario places in the water."""
        placed = [("dock.position", "the docking goal", tuple(self.dock.position))]
        # a tag in a wall or above the surface is never seen
        placed += [
            (f"tags[{i}]", f"tag {t.id}'s centre", tuple(self.dock.to_nav(t.position)))
            for i, t in enumerate(self.tags)
        ]
        starts = [("start.position", "the start", self.start)]
        starts += [(f"starts.{name}", f"start '{name}'", s) for name, s in self.starts.items()]
        for field_name, what, start in starts:
            if not start.docked:  # a docked start is where the dock is
                placed.append((field_name, what, tuple(start.pose(self.dock, 0.0)[0])))
                placed += [
                    (field_name, f"{what} jittered by ±{start.position_jitter_m:g} m", corner)
                    for corner in start.corners(self.dock)
                ]
        if self.usbl.position is not None:
            placed.append(("usbl", "the transceiver", tuple(self.usbl.position)))
        return placed

    def outside_water(self, p_ned: ArrayLike) -> str | None:
        """None when the NED point ``p_ned`` is in the scenario's water, else the extent it
        leaves ("the basin: …"), for a message."""
        if self.lake is None:  # a box: the area the vehicle is told is the basin itself
            return self.operating_area().outside(p_ned)
        n, e, d = (float(x) for x in np.asarray(p_ned, float))
        from icedock.sim.lake import bottom_depth, ice_draft  # lake.py builds on this module

        lake = self.lake
        (n0, n1), (e0, e1) = lake.north_m, lake.east_m
        hole = lake.hole_size_m / 2.0
        in_hole = abs(n - lake.hole_centre[0]) <= hole and abs(e - lake.hole_centre[1]) <= hole
        top = 0.0 if in_hole else ice_draft(lake)
        bottom = float(bottom_depth(lake, np.array(n), np.array(e)))
        if n0 <= n <= n1 and e0 <= e <= e1 and top <= d <= bottom:
            return None
        return (
            f"the lake: north {n0:g} to {n1:g} m, east {e0:g} to {e1:g} m, depth from the ice's"
            f" underside ({ice_draft(lake):g} m; 0 in the hole) to the bottom ({bottom:.1f} m"
            " there)"
        )

    def operating_area(self) -> OperatingArea:
        """The water as the vehicle is told it, a box (the map it is given: the basin's walls,
        floor and surface; the lake's shores, the surface in the hole, its deepest bottom)."""
        if self.lake is None:
            b = self.basin
            half_n, half_e = b.length / 2.0, b.width / 2.0
            return OperatingArea("the basin", (-half_n, half_n), (-half_e, half_e), (0.0, b.depth))
        from icedock.sim.lake import bottom_depth, grid

        lake = self.lake
        deepest = float(np.max(bottom_depth(lake, *np.meshgrid(*grid(lake), indexing="ij"))))
        depth = (0.0, float(np.ceil(deepest * 10.0) / 10.0))
        return OperatingArea(
            "the lake", lake.north_m, lake.east_m, depth, ("the surface in the hole", "its deepest")
        )

    def usbl_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The USBL transceiver's true position (NED) and attitude C_t^n."""
        u = self.usbl
        position = self.dock.position if u.position is None else u.position
        return np.asarray(position, float), euler_to_matrix(*np.deg2rad(u.rpy_deg))

    def true_tags(self) -> list[TagPrior]:
        """The tags as mounted: pose from the dock pose and the layout (what the simulator
        places)."""
        return [
            TagPrior(
                t.id,
                t.size,
                self.dock.to_nav(t.position),
                self.dock.c_d_n @ euler_to_matrix(*np.deg2rad(t.rpy_deg)) @ C_TAG_IN_DOCK,
                0.0,
                0.0,
            )
            for t in self.tags
        ]


@dataclass(frozen=True)
class Realisation:
    """One seed's draw of a scenario: the calibration the vehicle is told, the start, the
    current."""

    scenario: Scenario
    calibrated_tags: list[TagPrior]  # with the calibration's sigmas: for the vehicle's software
    start_position: np.ndarray
    start_c_b_n: np.ndarray
    current_ned: np.ndarray
    # the dock pose as surveyed, off the true one by the calibration's sigmas: (goal in NED, yaw)
    calibrated_dock: tuple[np.ndarray, float] = (np.zeros(3), 0.0)
    # the USBL transceiver as surveyed (position in NED, C_t^n), what the base computes fixes with
    surveyed_usbl: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.eye(3))
    # the real mountings' errors from the nominal ones the vehicle is told, in b: the camera's
    # lever arm (m) and rotation vector (rad), the DVL head's rotation vector (rad)
    camera_mount_error: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.zeros(3))
    # the DVL head's lever arm (m) and rotation vector (rad) off the nominal mounting
    dvl_mount_error: tuple[np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.zeros(3), np.zeros(3))
    )

    @property
    def true_tags(self) -> list[TagPrior]:
        """The tags as mounted (what the simulator places), not as the vehicle is told."""
        return self.scenario.true_tags()

    @property
    def true_usbl(self) -> tuple[np.ndarray, np.ndarray]:
        """The USBL transceiver as it is: position in NED and C_t^n."""
        return self.scenario.usbl_pose()


def realise(scenario: Scenario, rng: np.random.Generator, nose_offset: float = 0.91) -> Realisation:
    """Draw the tag and dock calibration, the start pose, the current, and the USBL, camera
    and DVL calibrations for one run.

    The calibration is the true pose perturbed by the calibration's own uncertainty, so the
    σ the vehicle is told is the σ of its actual error: per axis for the tags' positions and
    orientations, per axis for the docking goal and about z for the dock's yaw, per axis for
    the transceiver and the mountings.  (Each later addition is drawn after the earlier ones, so
    adding it left every earlier draw of a seed as it was.)  ``nose_offset``: the nose tip ahead
    of CO, m, for a start in the dock.
    """
    cal = scenario.calibration
    sigma_p, sigma_a = cal.sigma_position_m, np.deg2rad(cal.sigma_angle_deg)
    calibrated = []
    for spec, t in zip(scenario.tags, scenario.true_tags()):
        tag_p = sigma_p if spec.sigma_position_m is None else spec.sigma_position_m
        tag_a = sigma_a if spec.sigma_angle_deg is None else np.deg2rad(spec.sigma_angle_deg)
        calibrated.append(
            TagPrior(
                tag_id=t.tag_id,
                size=t.size,
                position=t.position + rng.normal(0.0, tag_p, 3),
                c_m_n=t.c_m_n @ Rotation.from_rotvec(rng.normal(0.0, tag_a, 3)).as_matrix(),
                sigma_position=tag_p,
                sigma_angle=tag_a,
            )
        )
    s = scenario.start
    jitter = rng.uniform(-1.0, 1.0, 3) * s.position_jitter_m * JITTER_AXES
    yaw_jitter = np.deg2rad(rng.uniform(-1.0, 1.0) * s.yaw_jitter_deg)
    current = np.asarray(scenario.current.velocity_mps, float)
    current = current + np.array([*rng.uniform(-1.0, 1.0, 2) * scenario.current.jitter_mps, 0.0])
    dock = scenario.dock
    calibrated_dock = (
        np.asarray(dock.position, float) + rng.normal(0.0, sigma_p, 3),
        float(np.deg2rad(dock.yaw_deg) + rng.normal(0.0, sigma_a)),
    )
    position, yaw = s.pose(dock, nose_offset)
    if not s.docked:
        position, yaw = position + s.jittered(dock, jitter), yaw + yaw_jitter

    def mount_error(m: MountCalibration) -> tuple[np.ndarray, np.ndarray]:
        return rng.normal(0.0, m.sigma_position_m, 3), rng.normal(
            0.0, np.deg2rad(m.sigma_angle_deg), 3
        )

    usbl_p, usbl_c = scenario.usbl_pose()
    dp, dtheta = mount_error(cal.usbl)
    surveyed_usbl = (usbl_p + dp, Rotation.from_rotvec(dtheta).as_matrix() @ usbl_c)
    camera_error = mount_error(cal.camera)
    dvl_error = mount_error(cal.dvl)
    return Realisation(
        scenario,
        calibrated,
        position,
        euler_to_matrix(0.0, 0.0, yaw),
        current,
        calibrated_dock,
        surveyed_usbl,
        camera_error,
        dvl_error,
    )


def scenario_path(name_or_file: str) -> Path:
    """A packaged scenario by name (``basin``) or a file path (a ``:start`` suffix is not part
    of it)."""
    p = Path(name_or_file)
    # a file, not a folder: a folder called "basin" where the user stands is not the scenario
    if p.suffix in (".yaml", ".yml") or p.is_file():
        return p
    return Path(str(resources.files("icedock.sim") / "scenarios" / f"{name_or_file}.yaml"))


class UnknownScenario(config.InputError):
    """A scenario name that names no scenario, or no start of it; ``message`` says which, for
    the caller to report where the name was written (a mission's ``scenario:``, an option)."""

    def __init__(self, name: str, message: str):
        self.message = message
        super().__init__([config.Diagnostic(name, 0, 0, message)])


def _named_start(name_or_file: str) -> tuple[str, str, str]:
    """(scenario, ":" or "", start) of ``NAME:START`` (a file's name is never split)."""
    if Path(name_or_file).is_file():
        return name_or_file, "", ""
    return name_or_file.partition(":")


def scenario_file(name_or_file: str) -> Path:
    """The file a run of scenario ``name_or_file`` (``NAME:START`` too) reads."""
    return scenario_path(_named_start(name_or_file)[0])


def start_source(name_or_file: str) -> tuple[str, int, int]:
    """(file, line, column) where the scenario ``name_or_file`` (``NAME:START`` too) writes
    the start a run takes, for a message about it (its first line for the default start)."""
    name, _, start = _named_start(name_or_file)
    path = scenario_path(name)
    node, src = config.read_yaml(path), config.Source(str(path))
    if start:
        return (src.file, *src.position(node["starts"], start))
    return (src.file, *src.position(node, "start" if "start" in node else None))


def load_scenario(name_or_file: str = "basin") -> Scenario:
    """A scenario by name or path; ``NAME:START`` takes the scenario's named start START
    (``basin:docked``) instead of its default one."""
    given = name_or_file
    name_or_file, named, start = _named_start(name_or_file)
    path = scenario_path(name_or_file)
    if not path.exists():
        packaged = sorted(
            q.stem for q in Path(str(resources.files("icedock.sim") / "scenarios")).glob("*.yaml")
        )
        raise UnknownScenario(
            given,
            "no such scenario: neither a file nor a packaged scenario"
            + config.did_you_mean(name_or_file, packaged)
            + f"; packaged: {', '.join(packaged)}",
        )
    scenario = config.load(Scenario, path)
    if named:  # "basin:" names no start: an error, not the default start
        if start not in scenario.starts:
            raise UnknownScenario(
                given,
                f"scenario '{scenario.name}' has no start '{start}'"
                + config.did_you_mean(start, scenario.starts)
                + f"; its starts: {', '.join(sorted(scenario.starts)) or 'none'}",
            )
        scenario = dataclasses.replace(scenario, start=scenario.starts[start])
    return scenario
