"""Sensor logs in MCAP (``icedock run --log FILE.mcap``): what the vehicle's localization saw.

Every sample as the vehicle received it (time of validity and of arrival, values, reported
covariance), what the localization service was built from (its configuration, the tags and
camera it was told, the start; :class:`~icedock.estimation.service.LocalizationSetup`), the
faults applied, the run's estimate at the control rate, and truth on its own channel.  Each
channel carries JSON messages with a JSON Schema, so the ``mcap`` library and Foxglove read
the file as it is; docs/localization_eval.md lists the channels and their fields.

Messages are written in the order things happened in the run (their ``sequence`` numbers
count up), with log time = simulation time: a sample at its arrival, the estimate after the
control step's fusion.  :func:`read_log` gives them back in that order, which is what makes a
replay (:mod:`icedock.app.replay`) reproduce the run's estimate exactly: Python writes floats
in JSON with the digits that read back to the same double.  Non-finite values (the DVL's NaN
velocity without bottom lock) are written as ``null`` and read back as NaN.
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from icedock import __version__, config
from icedock.config import Diagnostic, InputError
from icedock.contracts import (
    CalibrationPrior,
    CameraModel,
    CameraSample,
    DockContactSample,
    DvlSample,
    ImuSample,
    PoseEstimate,
    PressureSample,
    Sample,
    TagObservation,
    TagPrior,
    UsblSample,
    UsblTransceiverPrior,
    WaterTrackSample,
)
from icedock.estimation.config import LocalizationConfig
from icedock.estimation.service import LocalizationSetup

LOG_SCHEMA_VERSION = 1
PROFILE = "icedock"
SETUP, FAULTS, ESTIMATE, TRUTH = "/icedock/setup", "/icedock/faults", "/estimate", "/truth"
SAMPLE_TOPICS: dict[type[Sample], str] = {
    ImuSample: "/sensors/imu",
    DvlSample: "/sensors/dvl",
    WaterTrackSample: "/sensors/water_track",
    PressureSample: "/sensors/pressure",
    UsblSample: "/sensors/usbl",
    CameraSample: "/sensors/camera",
    DockContactSample: "/sensors/dock_contact",
}
TOPIC_SAMPLES = {topic: cls for cls, topic in SAMPLE_TOPICS.items()}

_NUMBER = {"type": ["number", "null"]}
_VECTOR = {"type": "array", "items": _NUMBER}
_MATRIX = {"type": "array", "items": _VECTOR}


def _schema_of(tp: Any) -> dict[str, Any]:
    """The JSON Schema of a field's type (arrays of numbers for numpy arrays)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is np.ndarray:
        return {"type": "array", "items": {"anyOf": [_NUMBER, _VECTOR]}}
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer"}
    if tp is float:
        return _NUMBER
    if origin is tuple and args and dataclasses.is_dataclass(args[0]):
        return {"type": "array", "items": _object_schema(args[0])}
    if origin in (tuple, list):
        return _VECTOR
    return {}


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """A sample class's field types, resolved once: resolving them per message was a sixth of
    a replay's time (the annotations are strings, compiled on each call)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _object_schema(cls: Any) -> dict[str, Any]:
    hints = _hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    return {
        "type": "object",
        "title": cls.__name__,
        "description": (cls.__doc__ or "").strip().split("\n\n")[0],
        "properties": {name: _schema_of(hints[name]) for name in fields},
        "required": fields,
    }


def _plain(value: Any) -> Any:
    """JSON-ready: arrays and tuples as lists, dataclasses as objects, non-finite as null."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def _array(value: Any) -> np.ndarray:
    return np.array(value, dtype=float)  # None (a non-finite value) reads as NaN


def _sample(cls: type[Sample], data: dict[str, Any]) -> Sample:
    """A sample back from its message (the inverse of :func:`_plain`)."""
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        value, tp = data[f.name], hints[f.name]
        if tp is np.ndarray:
            value = _array(value)
        elif tp is float:
            value = math.nan if value is None else float(value)
        elif typing.get_origin(tp) is tuple:  # a camera frame's tags
            value = tuple(
                TagObservation(int(t["tag_id"]), _array(t["pixels"]), _array(t["bearings"]))
                for t in value
            )
        kwargs[f.name] = value
    return cls(**kwargs)


def _arrays(data: dict[str, Any]) -> dict[str, Any]:
    """A control step's message with its vectors and matrices as arrays: as nested lists of
    floats a step took 7 kB, the bulk of a log read back."""
    return {k: _array(v) if isinstance(v, list) else v for k, v in data.items()}


def _ns(t: float) -> int:
    return max(0, round(t * 1e9))


class SensorLog:
    """Writes one run's log; :meth:`close` finishes the file (the runtime always calls it)."""

    def __init__(self, path: Path, setup: LocalizationSetup, run: dict[str, Any], faults: list):
        from mcap.writer import Writer

        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile=PROFILE, library=f"icedock {__version__}")
        self._channels: dict[str, int] = {}
        self._sequence = 0
        setup_schema = {
            "type": "object",
            "title": "LocalizationSetup",
            "description": "what the localization service was built and started from",
        }
        estimate_schema = _object_schema(PoseEstimate)
        truth_schema = {
            "type": "object",
            "title": "Truth",
            "description": "the simulator's true state at the control rate (evaluation only)",
            "properties": {
                "t": _NUMBER,
                "position": _VECTOR,
                "c_b_n": _MATRIX,
                "velocity_n": _VECTOR,
            },
        }
        schemas = {
            SETUP: setup_schema,
            FAULTS: {"type": "object", "title": "Faults", "description": "the faults applied"},
            ESTIMATE: estimate_schema,
            TRUTH: truth_schema,
            **{topic: _object_schema(cls) for cls, topic in SAMPLE_TOPICS.items()},
        }
        for topic, schema in schemas.items():
            schema_id = self._writer.register_schema(
                name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
        self._write(
            SETUP,
            0.0,
            {
                "log_schema_version": LOG_SCHEMA_VERSION,
                "icedock_version": __version__,
                "run": run,
                **_plain(setup),
            },
        )
        self._write(FAULTS, 0.0, {"faults": _plain(faults)})

    def _write(self, topic: str, t: float, data: dict[str, Any]) -> None:
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=_ns(t),
            publish_time=_ns(t),
            sequence=self._sequence,
            data=json.dumps(data, allow_nan=False).encode(),
        )
        self._sequence += 1

    def sample(self, sample: Sample) -> None:
        """A sample as it reaches the vehicle."""
        self._write(SAMPLE_TOPICS[type(sample)], sample.t_arrival, _plain(sample))

    def step(self, t: float, estimate: PoseEstimate, truth: Any) -> None:
        """A control step: the estimate the vehicle used, and the truth beside it."""
        self._write(ESTIMATE, t, _plain(estimate))
        self._write(
            TRUTH,
            t,
            {
                "t": t,
                "position": _plain(truth.position),
                "c_b_n": _plain(truth.c_b_n),
                "velocity_n": _plain(truth.c_b_n @ truth.nu[:3]),
            },
        )

    def close(self) -> None:
        """Finish the file: summary, index, footer."""
        self._writer.finish()
        self._file.close()


# --------------------------------------------------------------------------- reading
@dataclass
class Step:
    """A control step of the logged run: its time, estimate and truth (as logged)."""

    t: float
    estimate: dict[str, Any]
    truth: dict[str, Any] | None = None


@dataclass
class Log:
    """A log read back: the setup, the faults, and the run's events in order (a sample, or a
    control step)."""

    setup: LocalizationSetup
    run: dict[str, Any]
    faults: list
    events: list[Sample | Step]


def _bad(path: Path, message: str) -> InputError:
    return InputError([Diagnostic(str(path), 1, 1, message)])


def _messages(path: Path) -> Iterator[tuple[str, int, dict[str, Any]]]:
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            header = reader.get_header()
            if header.profile != PROFILE:
                raise _bad(path, f"not an icedock sensor log (MCAP profile {header.profile!r})")
            for _, channel, message in reader.iter_messages(log_time_order=False):
                try:
                    data = json.loads(message.data)
                except ValueError as exc:
                    raise _bad(
                        path, f"{channel.topic}: message {message.sequence}: {exc}"
                    ) from None
                yield channel.topic, message.sequence, data
    except OSError as exc:
        raise _bad(path, f"cannot read: {exc.strerror or exc}") from None
    except (McapError, EOFError, ValueError, KeyError, struct.error) as exc:
        raise _bad(path, f"not a complete MCAP file: {type(exc).__name__}: {exc}") from None


def _setup(path: Path, data: dict[str, Any]) -> LocalizationSetup:
    src = config.Source(str(path))
    cfg = config.build(LocalizationConfig, data["config"], src, "setup.config")
    camera = config.build(CameraModel, data["camera"], src, "setup.camera")
    src.raise_if_any()
    tags = tuple(
        TagPrior(
            int(t["tag_id"]),
            float(t["size"]),
            _array(t["position"]),
            _array(t["c_m_n"]),
            float(t["sigma_position"]),
            float(t["sigma_angle"]),
        )
        for t in data["tags"]
    )
    bound = [float(a) for a in data["max_acceleration"]]
    # absent from logs before the calibration states: every calibration taken as exact
    told = data.get("calibration", {})
    survey = told.get("usbl_transceiver")
    calibration = CalibrationPrior(
        None
        if survey is None
        else UsblTransceiverPrior(
            _array(survey["position"]),
            float(survey["sigma_position"]),
            float(survey["sigma_heading"]),
        ),
        float(told.get("dvl_alignment_sigma", 0.0)),
        float(told.get("camera_alignment_sigma", 0.0)),
    )
    return LocalizationSetup(
        cfg,
        tags,
        camera,
        (bound[0], bound[1], bound[2]),
        _array(data["start_position"]),
        float(data["start_yaw"]),
        _array(data["start_covariance"]),
        calibration,
        float(data.get("rest_s", 0.0)),  # absent from logs before the start at rest
    )


def read_log(path: Path) -> Log:
    """The log at ``path``, checked: InputError naming the file and the channel or message
    for anything that is not a complete icedock log of a known schema version."""
    setup: LocalizationSetup | None = None
    run: dict[str, Any] = {}
    faults: list = []
    events: list[Sample | Step] = []
    last = -1
    for topic, sequence, data in _messages(path):
        if sequence <= last:
            raise _bad(path, f"{topic}: message {sequence} out of order (after {last})")
        last = sequence
        try:
            if topic == SETUP:
                version = data.get("log_schema_version")
                if version != LOG_SCHEMA_VERSION:
                    raise _bad(
                        path,
                        f"log schema version {version!r}, this icedock reads {LOG_SCHEMA_VERSION}",
                    )
                setup, run = _setup(path, data), data.get("run", {})
            elif topic == FAULTS:
                faults = data["faults"]
            elif topic in TOPIC_SAMPLES:
                events.append(_sample(TOPIC_SAMPLES[topic], data))
            elif topic == ESTIMATE:
                events.append(Step(float(data["t"]), _arrays(data)))
            elif topic == TRUTH:
                # the control step's time is truth's: the estimate's own t is the filter's, which
                # lags the step by a sample at times (seen 8 ms behind at 627 s of a survey)
                step = events[-1] if events else None
                if not isinstance(step, Step) or step.truth is not None:
                    raise _bad(path, f"{TRUTH}: message {sequence} does not follow its estimate")
                step.t, step.truth = float(data["t"]), _arrays(data)
            else:
                raise _bad(path, f"unknown channel {topic!r} (message {sequence})")
        except (KeyError, TypeError, ValueError) as exc:
            raise _bad(path, f"{topic}: message {sequence}: bad field: {exc!r}") from None
    if setup is None:
        raise _bad(path, f"no {SETUP} message: not an icedock sensor log")
    if not any(isinstance(e, Step) for e in events):
        raise _bad(
            path,
            f"no {ESTIMATE} message: the run ended before its estimate began (a start in the"
            f" dock has none during its {setup.rest_s:g} s rest), so there is nothing to replay",
        )
    return Log(setup, run, faults, events)
