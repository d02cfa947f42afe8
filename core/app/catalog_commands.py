"""``icedock scenarios``, ``icedock faults`` and ``icedock missions``: what comes packaged.

Each lists from the installed package itself (the scenario files, the fault dataclasses, the
mission files), so the lists cannot drift from what ``icedock run`` accepts.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from importlib import resources
from pathlib import Path
from typing import Any

import click


def _first_comment(path: Path, width: int = 160) -> str:
    """A packaged file's description: its leading ``#`` comment (XML: a ``<!-- -->`` before
    ``<root>``; Groot2 writes others inside it), cut at a word before ``width`` characters."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".xml":
        start, end, root = text.find("<!--"), text.find("-->"), text.find("<root")
        words = text[start + 4 : end].split() if 0 <= start < end < root else []
    else:
        lines = []
        for line in text.splitlines():
            if not line.startswith("#"):
                break
            lines.append(line.lstrip("#"))
        words = " ".join(lines).split()
    out = ""
    for word in words:
        if len(out) + len(word) + 1 > width:
            return out + " …"
        out = f"{out} {word}" if out else word
    return out


def _packaged(package: str, pattern: str) -> list[Path]:
    return sorted(Path(str(resources.files(package))).glob(pattern))


def _emit(rows: list[dict[str, Any]], as_json: bool, text: str) -> None:
    click.echo(json.dumps(rows, indent=2, default=str) if as_json else text)


@click.command("scenarios")
@click.option("--json", "as_json", is_flag=True, help="print the list as JSON")
def scenarios_cmd(as_json: bool) -> None:
    """List the packaged scenarios, their named starts (``--scenario NAME[:START]``) and the
    IMU their vehicle carries (the ``sensors:`` section's ``imu.preset``).

    Example: ``icedock run missions/basin_docking.yaml --scenario basin:front``.
    """
    from icedock.sim.scenario import load_scenario

    rows = []
    for path in _packaged("icedock.sim", "scenarios/*.yaml"):
        scenario = load_scenario(path.stem)
        rows.append(
            {
                "name": path.stem,
                "starts": sorted(scenario.starts),
                "imu": scenario.sensors.imu.preset,
                "about": _first_comment(path),
            }
        )
    lines = []
    for r in rows:
        starts = ", ".join(f"{r['name']}:{s}" for s in r["starts"]) or "(only the default)"
        lines.append(
            f"{r['name']}\n    {r['about']}\n    named starts: {starts}\n    imu: {r['imu']}"
        )
    _emit(rows, as_json, "\n".join(lines))


def _field_type(tp: Any) -> str:
    args = typing.get_args(tp)
    if typing.get_origin(tp) is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if typing.get_origin(tp) is tuple and args and args[-1] is not Ellipsis:  # a vector
        return "[" + ", ".join(_field_type(a) for a in args) + "]"
    return getattr(tp, "__name__", str(tp)).replace("typing.", "")


def _bound(value: float | None, none: str) -> str:
    return none if value is None else f"{value:g}"


@click.command("faults")
@click.option("--json", "as_json", is_flag=True, help="print the list as JSON")
def faults_cmd(as_json: bool) -> None:
    """List the fault types a fault file can hold (``icedock run MISSION --faults FILE``, ``icedock
    campaign --faults FILE``) with their fields, units and an example.

    A fault file is a YAML list; every entry has a ``type``, and the windowed ones an optional
    ``start_s`` / ``end_s``.  Example: ``icedock run MISSION --faults my_faults.yaml``
    (the repository's sim/fault_specs/ has examples); docs/sensors.md describes each model.
    """
    from icedock.sim.faults import FAULT_TYPES
    from icedock.sim.sensor_suite import SENSORS

    rows: list[dict[str, Any]] = []
    examples = _examples()
    sensor_of = {fault: spec.name for spec in SENSORS for fault in spec.faults}
    for name, cls in FAULT_TYPES.items():
        hints = typing.get_type_hints(cls)
        fields: list[dict[str, Any]] = []
        for f in dataclasses.fields(cls):
            # a calibration error holds for the whole run: its window fields are refused
            if f.name == "type" or (not cls.WINDOWED and f.name in ("start_s", "end_s")):
                continue
            has_default = (
                f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            )
            default = (
                f.default
                if f.default is not dataclasses.MISSING
                else (f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
            )
            fields.append(
                {
                    "name": f.name,
                    "type": f.metadata.get("shown") or _field_type(hints[f.name]),
                    "unit": f.metadata.get("unit", ""),
                    "range": [f.metadata.get("min"), f.metadata.get("max")],
                    "required": not has_default,
                    "default": default,
                }
            )
        example = examples.get(name, "")
        rows.append(
            {
                "type": name,
                "about": " ".join((cls.__doc__ or "").split()),
                "windowed": cls.WINDOWED,
                # a sensor's name (its spec's faults), the world, or what the vehicle is told
                "acts_on": sensor_of.get(cls, "world" if cls.WINDOWED else "calibration"),
                "fields": fields,
                "example": example,
            }
        )
    lines = []
    for r in rows:
        lines.append(
            f"{r['type']}  (on: {r['acts_on']}"
            f"{'' if r['windowed'] else '; a calibration error: the whole run'})"
        )
        lines.append(f"    {r['about']}")
        for f in r["fields"]:
            unit = f" [{f['unit']}]" if f["unit"] else ""
            need = "required" if f["required"] else f"default {f['default']!r}"
            lo, hi = f["range"]
            bounds = (
                ""
                if lo is None and hi is None
                else f", {_bound(lo, '-inf')} to {_bound(hi, 'inf')}"
            )
            lines.append(f"    {f['name']}: {f['type']}{unit}{bounds}, {need}")
        lines.append(f"    example: {r['example']}")
    _emit(rows, as_json, "\n".join(lines))


def _examples() -> dict[str, str]:
    """Each fault type's line in the packaged ``sim/fault_specs/faults_example.yaml`` (one per
    type, realistic values; tests/test_cli_catalog.py keeps it complete and loadable)."""
    path = Path(str(resources.files("icedock.sim"))) / "fault_specs" / "faults_example.yaml"
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("- {type: "):
            entry = line.split("#", 1)[0].strip()
            out[entry.removeprefix("- {type: ").split(",")[0].rstrip("}").strip()] = entry
    return out


@click.command("missions")
@click.option("--json", "as_json", is_flag=True, help="print the list as JSON")
def missions_cmd(as_json: bool) -> None:
    """List the packaged missions; ``icedock run NAME`` runs one from any folder.

    Example: ``icedock run basin_docking --record out/run.rrd``.
    """
    rows = []
    for path in (
        _packaged("icedock.missions", "*.yaml")
        + _packaged("icedock.missions", "*.xml")
        + _packaged("icedock.missions", "examples/*")
    ):
        name = path.relative_to(Path(str(resources.files("icedock.missions")))).as_posix()
        rows.append({"name": name, "about": _first_comment(path)})
    _emit(rows, as_json, "\n".join(f"{r['name']}\n    {r['about']}" for r in rows))


def register(group: click.Group) -> None:
    """Add the catalog commands (scenarios, faults, missions) to the ``icedock`` group."""
    for command in (scenarios_cmd, faults_cmd, missions_cmd):
        group.add_command(command)
