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
    beside = Path(mission.file).parent / named
    return str(beside) if beside.suffix in (".yaml", ".yml") and beside.exists() else named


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
