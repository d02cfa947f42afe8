"""The front camera as a sensor: frames at its rate, rendered (MuJoCo + OpenCV's detector) or
geometric (projected corners with the detector's calibrated errors), with the camera-side faults
(turbidity, marker occlusion).  The two implementations are ``camera.RenderedCamera`` and
``geometric_camera.GeometricCamera``; docs/camera.md compares them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Literal, Sequence

import numpy as np
from icedock.config import Ranged
from icedock.contracts import CameraModel, CameraSample, TagPrior, tag_corners
from icedock.sim import frames
from icedock.sim.faults import FaultSchedule, MarkerOcclusion, Turbidity
from icedock.sim.geometric_camera import GeometricCamera, GeometricCameraParams
from icedock.sim.sensing import (
    CameraMode,
    ScheduledSensor,
    SensorCounters,
    SensorSetup,
    SensorSpec,
)

if TYPE_CHECKING:  # imported at run time only when rendering (it loads the GL stack)
    from icedock.sim.camera import RenderedCamera


@dataclass(frozen=True)
class CameraConfig(Ranged):
    """The ``camera`` section: rate, latency, water and the geometric model (both modes)."""

    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 60.0, "unit": "Hz"})
    # exposure to detections out
    latency_s: float = field(default=0.05, metadata={"min": 0.0, "unit": "s"})
    # None: clear water
    visibility_m: float | None = field(default=None, metadata={"min": 0.01, "unit": "m"})
    # the MuJoCo camera rendered in "render" mode: the vehicle has one, the front camera
    name: Literal["front"] = "front"
    geometric: GeometricCameraParams = field(default_factory=GeometricCameraParams)


@dataclass
class CameraCounters(SensorCounters):
    """A sensor's counters plus the frames culled (not rendered: no tag corner in view)."""

    culled: int = 0

    def as_dict(self) -> dict:
        """As :meth:`SensorCounters.as_dict`, with ``culled`` (0 in geometric mode)."""
        return super().as_dict() | {"culled": self.culled}


class Camera(ScheduledSensor[CameraConfig]):
    """The front camera at its rate, rendered or geometric, with the camera-side faults."""

    NAME = "camera"

    def __init__(
        self,
        sim,
        config: CameraConfig,
        mode: CameraMode,
        model: CameraModel,
        tags: Sequence[TagPrior] | None,
        rng,
        faults: FaultSchedule,
    ):
        super().__init__(config)
        self.faults = faults
        self.mode = mode
        self.counters: CameraCounters = CameraCounters()
        # fn() -> whether this frame's image is wanted though it shows no tag (a recording
        # that logs it): set by the recorder, so culling never leaves a stale image in view
        self.image_wanted: Callable[[], bool] | None = None
        self._visibility = config.visibility_m
        self.impl: RenderedCamera | GeometricCamera
        if mode == "render":
            from icedock.sim.camera import RenderedCamera  # the GL stack only when rendering

            self.impl = RenderedCamera(
                sim.model,
                config.name,
                model,
                visibility=self._visibility,
                cull_corners=_corners_mj(tags) if tags else None,
            )
        else:
            if tags is None:  # a scenario without tags passes [], and sees none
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
            wanted = self.image_wanted is not None and self.image_wanted()
            sample = self.impl.sample(data, self.config.latency_s, image_wanted=wanted)
            self.counters.culled = self.impl.culled
        self.counters.samples += 1
        occlusions = self.faults.active(MarkerOcclusion, truth.t)
        if occlusions:
            kept = tuple(o for o in sample.tags if not any(f.covers(o.tag_id) for f in occlusions))
            self.counters.dropped["fault_occlusion"] += len(sample.tags) - len(kept)
            sample = CameraSample(t_valid=sample.t_valid, t_arrival=sample.t_arrival, tags=kept)
        return sample

    @property
    def wall_s(self) -> dict[str, float]:
        """Seconds spent rendering and detecting (geometric: detecting) since the start."""
        return self.impl.wall_s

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


def _corners_mj(tags: Sequence[TagPrior]) -> np.ndarray:
    """Every tag's black-square corners, in MuJoCo's world (4N, 3): what culling looks for."""
    return frames.ned_to_mj(
        np.concatenate([t.position + tag_corners(t.size) @ t.c_m_n.T for t in tags])
    )


def _build(config: CameraConfig, run: SensorSetup) -> Camera | None:
    """The camera in the run's mode, or none (mode "off")."""
    if run.camera_mode == "off":
        return None
    return Camera(
        run.sim,
        config,
        run.camera_mode,
        run.camera_model,
        run.tags,
        run.rng(Camera.NAME),
        run.faults,
    )


SENSOR = SensorSpec(
    Camera.NAME, CameraConfig, CameraSample, _build, faults=(MarkerOcclusion, Turbidity)
)
