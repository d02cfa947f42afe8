"""The scenario a run flies: ``--scenario``, else the mission's own ``scenario:``, else the
basin (light: ``icedock validate`` checks a mission's scenario without building a run)."""

from __future__ import annotations

from pathlib import Path

from icedock.config import Diagnostic, InputError
from icedock.missions.model import Mission
from icedock.sim.scenario import Scenario, UnknownScenario, load_scenario


def scenario_name(mission: Mission, given: str | None) -> str:
    """--scenario, else the mission's own (a file named relative to the mission), else basin."""
    if given is not None:
        return given
    named = mission.scenario
    if named is None:
        return "basin"
    found = file_beside(named, Path(mission.file).parent)
    return named if found is None else f"{found[0]}{found[1]}"


def file_beside(named: str, folder: Path) -> tuple[Path, str] | None:
    """The scenario file in ``folder`` that a mission's ``scenario: named`` names, and the
    ``:START`` it adds ("" for none); None for a packaged scenario.  ``FILE.yaml:START`` too:
    tested whole, it named no file, and the one of that name in the working folder was flown."""
    file, colon, start = named.partition(":")
    for name, tail in ((named, ""), (file, colon + start)):
        beside = folder / name
        if beside.suffix in (".yaml", ".yml") and beside.is_file():
            return beside, tail
    return None


def load_run_scenario(mission: Mission | None, given: str | None) -> Scenario:
    """The run's scenario (see :func:`scenario_name`; basin when the mission did not load).  A
    name that names no scenario or start is reported where it was written: at ``--scenario``,
    or at the mission's ``scenario:``."""
    try:
        return load_scenario(scenario_name(mission, given) if mission else given or "basin")
    except UnknownScenario as exc:
        if given is not None:
            raise InputError([Diagnostic("--scenario", 0, 0, f"{given}: {exc.message}")]) from None
        if mission is None or mission.scenario_pos is None:
            raise
        at = mission.scenario_pos
        message = f"scenario '{mission.scenario}': {exc.message}"
        raise InputError([Diagnostic(at.file, at.line, at.column, message)]) from None
