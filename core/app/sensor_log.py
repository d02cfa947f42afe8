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
import io
import json
import math
import struct
import types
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
from icedock.estimation.service import LocalizationSetup, time_tick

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

_NUMBER = {"type": ["number", "null"]}  # null: a non-finite value (the writer's NaN)
# what a setup's numbers are: its configuration takes no NaN ("finite" is icedock's keyword,
# an annotation to other JSON Schema readers)
_FINITE = {"type": "number", "finite": True}


@dataclass(frozen=True)
class Truth:
    """The simulator's true state at a control step, for evaluation only."""

    t: float
    position: np.ndarray
    c_b_n: np.ndarray
    velocity_n: np.ndarray


def _sized(*shape: int, number: dict[str, Any] = _NUMBER) -> dict[str, Any]:
    """Nested arrays of ``shape`` of ``number``."""
    schema = number
    for n in reversed(shape):
        schema = {"type": "array", "items": schema, "minItems": n, "maxItems": n}
    return schema


def _told(*shape: int) -> dict[str, Any]:
    """An array of the setup's, finite as the configuration it came from."""
    return _sized(*shape, number=_FINITE)


def _at_least(minimum: float) -> dict[str, Any]:
    return {**_FINITE, "minimum": minimum}


# What the field types do not say: the arrays' shapes (every array field has one) and the
# ranges the run's own configuration enforces (StartPrior, the scenario's tags and σ).  The
# setup's configuration and camera are objects here: config.build checks them, as it checks
# the configuration files they came from.
FIELDS: dict[tuple[type, str], dict[str, Any]] = {
    (ImuSample, "gyro"): _sized(3),
    (ImuSample, "accel"): _sized(3),
    (DvlSample, "velocity"): _sized(3),
    (WaterTrackSample, "velocity"): _sized(3),
    (UsblSample, "position"): _sized(2),
    (UsblSample, "covariance"): _sized(2, 2),
    (TagObservation, "pixels"): _sized(4, 2),
    (TagObservation, "bearings"): _sized(4, 3),
    (TagObservation, "sigma_px"): {"type": ["number", "null"], "exclusiveMinimum": 0.0},
    (PoseEstimate, "t"): _FINITE,  # a control step's time
    (PoseEstimate, "position"): _sized(3),
    (PoseEstimate, "c_b_n"): _sized(3, 3),
    (PoseEstimate, "velocity_b"): _sized(3),
    (PoseEstimate, "angular_rate_b"): _sized(3),
    (PoseEstimate, "covariance"): _sized(9, 9),
    (Truth, "t"): _FINITE,
    (Truth, "position"): _sized(3),
    (Truth, "c_b_n"): _sized(3, 3),
    (Truth, "velocity_n"): _sized(3),
    (LocalizationSetup, "config"): {"type": "object"},
    (LocalizationSetup, "camera"): {"type": "object"},
    (LocalizationSetup, "start_position"): _told(3),
    (LocalizationSetup, "start_covariance"): _told(9, 9),
    (LocalizationSetup, "rest_s"): _at_least(0.0),
    (TagPrior, "size"): _at_least(0.01),
    (TagPrior, "position"): _told(3),
    (TagPrior, "c_m_n"): _told(3, 3),
    (TagPrior, "sigma_position"): _at_least(0.0),
    (TagPrior, "sigma_angle"): _at_least(0.0),
    (UsblTransceiverPrior, "position"): _told(3),
    (UsblTransceiverPrior, "sigma_position"): _at_least(0.0),
    (UsblTransceiverPrior, "sigma_heading"): _at_least(0.0),
    (CalibrationPrior, "dvl_alignment_sigma"): _at_least(0.0),
    (CalibrationPrior, "camera_alignment_sigma"): _at_least(0.0),
}


def _schema_of(tp: Any, number: dict[str, Any]) -> dict[str, Any]:
    """The JSON Schema of a field's type, its numbers ``number``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer"}
    if tp is float:
        return number
    if dataclasses.is_dataclass(tp):
        return _object_schema(tp, number)
    if origin in (typing.Union, types.UnionType):  # X | None
        (inner,) = (a for a in args if a is not type(None))
        schema = _schema_of(inner, number)
        return {**schema, "type": [schema["type"], "null"]}
    if args and args[-1] is Ellipsis:  # tuple[X, ...]
        return {"type": "array", "items": _schema_of(args[0], number)}
    if origin is tuple:  # tuple[float, float, float]
        return _sized(len(args), number=number)
    raise TypeError(f"no JSON Schema for {tp!r}: give its field one in FIELDS")


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """A sample class's field types, resolved once: resolving them per message was a sixth of
    a replay's time (the annotations are strings, compiled on each call)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _object_schema(
    cls: Any, number: dict[str, Any] = _NUMBER, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """A dataclass's message: its fields (required unless they have a default), no others
    but ``extra``."""
    hints = _hints(cls)
    fields = dataclasses.fields(cls)
    properties = {
        f.name: FIELDS.get((cls, f.name)) or _schema_of(hints[f.name], number) for f in fields
    }
    return {
        "type": "object",
        "title": cls.__name__,
        "description": (cls.__doc__ or "").strip().split("\n\n")[0],
        "properties": properties | (extra or {}),
        "required": [
            f.name
            for f in fields
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ],
        "additionalProperties": False,
    }


SETUP_SCHEMA = _object_schema(
    LocalizationSetup,
    _FINITE,
    {
        "log_schema_version": {"type": "integer"},
        "icedock_version": {"type": "string"},
        "run": {"type": "object"},
    },
)
SETUP_SCHEMA["description"] = "what the localization service was built and started from"
# each channel's schema, as the writer registers it and the reader checks every message
SCHEMAS: dict[str, dict[str, Any]] = {
    SETUP: SETUP_SCHEMA,
    FAULTS: {
        "type": "object",
        "title": "Faults",
        "description": "the faults applied (each checked by the fault loader)",
        "properties": {"faults": {"type": "array", "items": {"type": "object"}}},
        "required": ["faults"],
        "additionalProperties": False,
    },
    ESTIMATE: _object_schema(PoseEstimate),
    TRUTH: _object_schema(Truth),
    **{topic: _object_schema(cls) for cls, topic in SAMPLE_TOPICS.items()},
}


class SchemaError(ValueError):
    """A message that is not its channel's schema: the field, what was expected and what the
    message has."""


# JSON's types by the Python types json.loads gives ("integer": a whole number, a number too);
# bool before int, which it is a subclass of: JSON's true is not a number
_KINDS = {
    type(None): "null",
    bool: "boolean",
    int: "integer",
    float: "number",
    str: "string",
    list: "array",
    dict: "object",
}


def _kind(value: Any) -> str:
    """The JSON type of a decoded value (of YAML's subclasses too, a bag's setup file)."""
    kind = _KINDS.get(type(value))
    if kind is None:
        kind = next((k for cls, k in _KINDS.items() if isinstance(value, cls)), "unknown")
    return kind


def _expected(schema: dict[str, Any]) -> str:
    """What ``schema`` asks for, in words: "3 numbers", "a 2×2 array of numbers"."""
    kinds = schema.get("type", [])
    kinds = [kinds] if isinstance(kinds, str) else kinds
    shape, inner = [], schema
    while inner.get("minItems") is not None and inner.get("minItems") == inner.get("maxItems"):
        shape.append(inner["minItems"])
        inner = inner["items"]
    if len(shape) == 1:
        words = f"{shape[0]} numbers"
    elif shape:
        words = f"a {'×'.join(map(str, shape))} array of numbers"
    elif "array" in kinds:
        items = schema["items"]
        if items.get("type") == "object":
            words = f"an array of {items['title'] + ' ' if 'title' in items else ''}objects"
        else:
            words = f"an array of {_expected(items)}"
    elif "object" in kinds:
        words = f"a {schema['title']} object" if "title" in schema else "an object"
    else:
        number = "a finite number" if schema.get("finite") else "a number"
        words = {"boolean": "true or false", "integer": "an integer", "string": "a string"}.get(
            kinds[0], number
        )
        if "minimum" in schema:
            words += f" ≥ {schema['minimum']:g}"
        if "exclusiveMinimum" in schema:
            words += f" > {schema['exclusiveMinimum']:g}"
    return words + (" or null" if "null" in kinds else "")


# the exact Python types of decoded JSON an array of numbers may hold, without a look at each
_PLAIN = {id(_NUMBER): (float, int, type(None)), id(_FINITE): (float, int)}


def _float_ok(value: float) -> bool:
    """Whether a decoded number is one float64 holds (not a 400-digit integer)."""
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _plain_items(schema: dict[str, Any], values: list[Any]) -> bool:
    """Whether every item of an array is a plain number ``schema`` takes, seen at a glance."""
    plain = _PLAIN.get(id(schema))
    if plain is None or not all(type(v) in plain for v in values):
        return False
    try:  # an integer float64 cannot hold raises, as does a non-finite one where refused
        return all(map(math.isfinite, (v for v in values if v is not None))) or (schema is _NUMBER)
    except OverflowError:
        return False


def check(schema: dict[str, Any], value: Any, field: str = "") -> None:
    """Raise :class:`SchemaError` for the first place where ``value`` (decoded JSON) is not
    ``schema``: the subset of JSON Schema that :data:`SCHEMAS` uses."""

    def bad(why: str) -> SchemaError:
        got = json.dumps(value, default=repr)
        got = got if len(got) <= 80 else got[:77] + "..."
        return SchemaError(f"{f'field {field!r}: ' if field else ''}{why}, got {got}")

    kind = _kind(value)
    allowed = schema.get("type", kind)
    allowed = [allowed] if isinstance(allowed, str) else allowed
    if kind not in allowed and not (kind == "integer" and "number" in allowed):
        raise bad(f"expected {_expected(schema)}")
    if kind in ("integer", "number"):
        if not _float_ok(value):
            raise bad("expected a number float64 holds")
        if schema.get("finite") and not math.isfinite(value):
            raise bad(f"expected {_expected(schema)}")
        if value < schema.get("minimum", value) or value <= schema.get(
            "exclusiveMinimum", value - 1
        ):
            raise bad(f"expected {_expected(schema)}")
    if kind == "array":
        if not schema.get("minItems", 0) <= len(value) <= schema.get("maxItems", len(value)):
            raise bad(f"expected {_expected(schema)}")
        items = schema.get("items", {})
        if not _plain_items(items, value):  # the bulk of a log: it halves the time of a check
            for i, item in enumerate(value):
                check(items, item, f"{field}[{i}]")
    elif kind == "object":
        properties = schema.get("properties", {})
        for name in schema.get("required", ()):
            if name not in value:
                raise SchemaError(f"missing field {f'{field}.{name}' if field else name!r}")
        for name, item in value.items():
            inner = properties.get(name)
            if inner is None and schema.get("additionalProperties") is False:
                raise SchemaError(
                    f"unknown field {f'{field}.{name}' if field else name!r}"
                    + config.did_you_mean(str(name), properties)
                )
            if inner is not None and not _plain_items(inner, [item]):
                check(inner, item, f"{field}.{name}" if field else name)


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


def _build(cls: type, data: dict[str, Any], **given: Any) -> Any:
    """A dataclass back from its checked message (the inverse of :func:`_plain`): the fields
    ``given`` as they are, the absent ones at their defaults."""
    hints = _hints(cls)
    kwargs = {
        name: _value(hints[name], data[name])
        for name in (f.name for f in dataclasses.fields(cls))
        if name in data and name not in given
    }
    return cls(**kwargs, **given)


def _value(tp: Any, value: Any) -> Any:
    if tp is np.ndarray:
        return _array(value)
    if tp is float:
        return math.nan if value is None else float(value)
    if value is None or tp in (bool, int):
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):  # a class, not an instance
        return _build(tp, value)
    args = [a for a in typing.get_args(tp) if a is not type(None) and a is not Ellipsis]
    if typing.get_origin(tp) in (typing.Union, types.UnionType):  # X | None, not None here
        return _value(args[0], value)
    if len(args) == 1:  # tuple[X, ...]
        return tuple(_value(args[0], v) for v in value)
    return tuple(_value(a, v) for a, v in zip(args, value))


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
        for topic, schema in SCHEMAS.items():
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
    start_s: float = 0.0  # when the estimate starts without a rest (a bag's first IMU sample)


def _bad(path: Path, message: str) -> InputError:
    return InputError([Diagnostic(str(path), 1, 1, message)])


MAGIC = b"\x89MCAP0\r\n"  # an MCAP file's first and last 8 bytes


def _records(path: Path) -> Iterator[tuple[Any, Any, Any]]:
    """The (schema, channel, message) records of the MCAP file at ``path``, in file order;
    InputError for a file that is not a whole MCAP file of icedock's profile."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.stream_reader import CRCValidationError
    from zstandard import ZstdError

    # what the reader raises on damaged bytes: its own errors and those of what it reads with,
    # and a damaged length it allocates (MemoryError) or offset it seeks to (OSError)
    damaged = (
        McapError,
        ZstdError,
        EOFError,
        ValueError,
        KeyError,
        struct.error,
        MemoryError,
        OSError,
    )
    damage = {
        ZstdError: "a zstd chunk there does not decompress",
        CRCValidationError: "a chunk there does not match its CRC",
    }
    try:
        with path.open("rb") as f:
            size = f.seek(0, io.SEEK_END)
            f.seek(max(0, size - len(MAGIC)))
            tail = f.read()
            f.seek(0)
            if f.read(len(MAGIC)) != MAGIC:
                raise _bad(path, "not a complete MCAP file: it does not begin with MCAP's magic")
            if size < 2 * len(MAGIC) or tail != MAGIC:
                raise _bad(
                    path, f"not a complete MCAP file: cut short at byte {size}, before its footer"
                )
            f.seek(0)
            reader = make_reader(f, validate_crcs=True)  # the CRCs catch damage zstd lets by
            try:
                profile = reader.get_header().profile
                if profile != PROFILE:
                    raise _bad(path, f"not an icedock sensor log (MCAP profile {profile!r})")
                yield from reader.iter_messages(log_time_order=False)
            except damaged as exc:
                why = damage.get(type(exc), "a record there is damaged")
                raise _bad(
                    path,
                    f"not a complete MCAP file: damaged, reading stopped at byte {f.tell()} of"
                    f" {size}: {why}",
                ) from None
    except OSError as exc:
        raise _bad(path, f"cannot read: {exc.strerror or exc}") from None


def _check_channel(path: Path, schema: Any, channel: Any, first: str) -> None:
    """A channel of the log is one of icedock's, with its schema and encodings (``first``:
    its first message, for the message)."""
    expected = SCHEMAS.get(channel.topic)
    if expected is None:
        raise _bad(
            path,
            f"unknown channel {channel.topic!r} ({first}); an icedock log has "
            + ", ".join(SCHEMAS),
        )
    name, encoding = (schema.name, schema.encoding) if schema is not None else (None, None)
    if (name, encoding, channel.message_encoding) != (expected["title"], "jsonschema", "json"):
        raise _bad(
            path,
            f"channel {channel.topic}: schema {name!r} ({encoding}), messages in"
            f" {channel.message_encoding}; expected schema {expected['title']!r} (jsonschema),"
            " messages in json",
        )


def _check_quiet_channels(path: Path, checked: set[int]) -> None:
    """The channels without a message are icedock's too (the summary lists every channel; a
    whole file has one, as _records made sure)."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        return
    for channel in summary.channels.values():
        if channel.id not in checked:
            schema = summary.schemas.get(channel.schema_id)
            _check_channel(path, schema, channel, "no message")


def _setup(path: Path, data: Any) -> LocalizationSetup:
    """The setup of a log's /icedock/setup message (or of a bag's setup file), checked."""
    check(SETUP_SCHEMA, data)
    src = config.Source(str(path))
    cfg = config.build(LocalizationConfig, data["config"], src, "setup.config")
    camera = config.build(CameraModel, data["camera"], src, "setup.camera")
    src.raise_if_any()
    # calibration is absent from logs before the calibration states (every one exact), rest_s
    # from those before the start at rest: their defaults
    try:
        return _build(LocalizationSetup, data, config=cfg, camera=camera)
    except ValueError as exc:  # the setup's own checks (a start covariance not definite)
        raise SchemaError(str(exc)) from None


def _faults(path: Path, data: Any) -> list:
    """The faults of a log's /icedock/faults message, checked as the fault loader checks a
    fault file."""
    from icedock.sim.faults import parse_faults

    check(SCHEMAS[FAULTS], data)
    src = config.Source(str(path))
    parse_faults(data["faults"], src)
    src.raise_if_any()
    return data["faults"]


def _complete(data: dict[str, Any], what: str) -> None:
    """Every number of a step's message is there and finite: a sensor sample may lack one
    (the filter counts it a rejection), the run's estimate and truth may not."""
    for key, value in data.items():
        if not np.all(np.isfinite(np.asarray(value, float))):
            raise SchemaError(f"{what}'s {key} holds a null or non-finite number")


def read_log(path: Path) -> Log:
    """The log at ``path``, checked: InputError naming the file and the channel or message
    for anything that is not a complete icedock log of a known schema version, every message
    against its channel's schema (:data:`SCHEMAS`)."""
    setup: LocalizationSetup | None = None
    run: dict[str, Any] = {}
    faults: list = []
    events: list[Sample | Step] = []
    last, last_step, last_estimate = -1, -math.inf, -math.inf
    checked: set[int] = set()  # the channels whose schema and encodings were checked
    once: dict[str, int] = {}  # SETUP and FAULTS: the sequence of the message read
    for schema, channel, message in _records(path):
        topic, sequence = channel.topic, message.sequence
        if channel.id not in checked:
            _check_channel(path, schema, channel, f"message {sequence}")
            checked.add(channel.id)
        where = f"channel {topic}, message {sequence} (log time {message.log_time / 1e9:g} s)"
        try:
            if sequence <= last:
                raise SchemaError(f"out of order (after message {last})")
            last = sequence
            try:
                data = json.loads(message.data)
            except ValueError as exc:
                raise SchemaError(f"not JSON: {exc}") from None
            except RecursionError:
                raise SchemaError("not JSON icedock reads: nested too deep") from None
            if topic in (SETUP, FAULTS) and topic in once:
                raise SchemaError(f"a second {topic} message (the first is message {once[topic]})")
            if topic == SETUP:
                if events or faults:  # what came before was read without it
                    raise SchemaError(f"{SETUP} must be the log's first message")
                version = data.get("log_schema_version") if isinstance(data, dict) else None
                if isinstance(data, dict) and version != LOG_SCHEMA_VERSION:
                    raise _bad(
                        path,
                        f"log schema version {version!r}, this icedock reads {LOG_SCHEMA_VERSION}",
                    )
                setup, run = _setup(path, data), data.get("run", {})
            elif topic == FAULTS:
                faults = _faults(path, data)
            if topic in (SETUP, FAULTS):  # a log is one run: one setup, one list of faults
                once[topic] = sequence
            else:
                check(SCHEMAS[topic], data)
            if topic in TOPIC_SAMPLES:
                events.append(_build(TOPIC_SAMPLES[topic], data))
            elif topic == ESTIMATE:
                _complete(data, "the run's estimate")
                # a log without truth times its steps by the estimate's t: in order too
                if data["t"] < last_estimate:
                    raise SchemaError(
                        f"out of time order: t {data['t']:g} s is before the last estimate's"
                        f" {last_estimate:g} s"
                    )
                last_estimate = float(data["t"])
                events.append(Step(last_estimate, _arrays(data)))
            elif topic == TRUTH:
                # the control step's time is truth's: the estimate's own t is the filter's, which
                # lags the step by a sample at times (seen 8 ms behind at 627 s of a survey)
                step = events[-1] if events else None
                if not isinstance(step, Step) or step.truth is not None:
                    raise SchemaError(f"does not follow its {ESTIMATE}")
                _complete(data, "truth")
                if data["t"] <= last_step:
                    raise SchemaError(
                        f"out of time order: t {data['t']:g} s is not after the last step's"
                        f" {last_step:g} s"
                    )
                last_step = step.t = float(data["t"])
                step.truth = _arrays(data)
        except SchemaError as exc:
            raise _bad(path, f"{where}: {exc}") from None
        except InputError as exc:  # the configuration's or the fault loader's own diagnostics
            raise InputError(
                [dataclasses.replace(d, message=f"{where}: {d.message}") for d in exc.diagnostics]
            ) from None
    _check_quiet_channels(path, checked)
    if setup is None:
        raise _bad(path, f"no {SETUP} message: not an icedock sensor log")
    if not any(isinstance(e, ImuSample) for e in events):
        raise _bad(path, f"no {SAMPLE_TOPICS[ImuSample]} message: the estimate runs on the IMU")
    if not any(isinstance(e, Step) for e in events):
        raise _bad(
            path,
            f"no {ESTIMATE} message: the run ended before its estimate began (a start in the"
            f" dock has none during its {setup.rest_s:g} s rest), so there is nothing to replay",
        )
    first = next(e for e in events if isinstance(e, Step))
    if time_tick(first.t) < time_tick(setup.rest_s):  # the service has no estimate yet then
        raise _bad(
            path,
            f"{SETUP}: rest_s {setup.rest_s:g} s outlasts the first {ESTIMATE} step at"
            f" {first.t:g} s: the run had its estimate from the rest's end",
        )
    return Log(setup, run, faults, events)
