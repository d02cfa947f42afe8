"""Run recordings for Rerun: truth beside estimate, waypoints, tree status, on the sim timeline.

Entity layout (documented in docs/recording.md):

    world/basin, world/dock              static geometry (boxes, the dock axis)
    world/tags/<id>                       true tag corners (static)
    vehicle/truth, vehicle/estimate       Transform3D (NED, the recording's world frame)
    vehicle/truth/path, .../estimate/path trajectories (LineStrips3D, appended as the run goes)
    guidance/waypoint                     the active waypoint (Points3D)
    tree/status                           status changes of the mission tree's nodes (TextLog)
    metrics/...                           scalars: position error, heading error, switch force (N)
    docking/state                         docking_state changes with docking_error (TextLog)
    docking/score_<checker>               each docking-condition score (scalars)
    events                                rejections, faults, errors (TextLog)

The stream is written to the file as the run goes (``RecordingStream.save``), so a run that
dies still leaves a readable recording; :meth:`Recorder.close` flushes it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

TIMELINE = "sim_time"


class Recorder:
    """Thin wrapper over a Rerun ``RecordingStream`` that writes to one ``.rrd`` file."""

    def __init__(self, path: str | Path, run_id: str):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream("icedock", recording_id=run_id)
        self.rec.save(str(self.path))
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)  # NED
        self._paths: dict[str, list[np.ndarray]] = {}

    def time(self, t: float) -> None:
        self.rec.set_time(TIMELINE, duration=float(t))

    def static_boxes(self, entity: str, centres, half_sizes, colors=None) -> None:
        self.rec.log(entity, rr.Boxes3D(centers=centres, half_sizes=half_sizes, colors=colors), static=True)

    def static_points(self, entity: str, points, radii: float = 0.02, colors=None, labels=None) -> None:
        self.rec.log(entity, rr.Points3D(points, radii=radii, colors=colors, labels=labels), static=True)

    def pose(self, entity: str, position: np.ndarray, c_b_n: np.ndarray, keep_path_every: int = 10) -> None:
        """Log a pose and extend its trajectory (one path vertex every ``keep_path_every`` calls)."""
        q = Rotation.from_matrix(c_b_n).as_quat()
        self.rec.log(entity, rr.Transform3D(translation=position, quaternion=rr.Quaternion(xyzw=q)))
        path = self._paths.setdefault(entity, [])
        path.append(np.asarray(position, float).copy())
        if len(path) % keep_path_every == 1:
            self.rec.log(f"{entity}/path", rr.LineStrips3D([np.array(path[::keep_path_every])]))

    def point(self, entity: str, position, radius: float = 0.08, color=(255, 200, 0), label: str | None = None) -> None:
        self.rec.log(entity, rr.Points3D([position], radii=radius, colors=[color], labels=[label] if label else None))

    def scalar(self, entity: str, value: float) -> None:
        self.rec.log(entity, rr.Scalars(float(value)))

    def text(self, entity: str, message: str, level: str = "INFO") -> None:
        self.rec.log(entity, rr.TextLog(message, level=level))

    def image(self, entity: str, rgb: np.ndarray) -> None:
        self.rec.log(entity, rr.Image(rgb).compress(jpeg_quality=80))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def read_chunks(path: str | Path) -> dict[str, list]:
    """A recording read back with Rerun's own reader: entity path → its chunks' Arrow record batches."""
    from rerun.chunk import RrdReader

    out: dict[str, list] = {}
    for chunk in RrdReader(Path(path)).store().stream().to_chunks():
        out.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
    return out
