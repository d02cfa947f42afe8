"""The mission language (YAML and BehaviorTree.CPP XML), its executive and the example missions.

``load(path)`` is the one entry point: parse, validate, and raise a single :class:`InputError`
with every problem found, or return the :class:`~icedock.missions.model.Mission`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from icedock.behaviors.registry import REGISTRY, Registry
from icedock.config import InputError
from icedock.missions.loader import parse
from icedock.missions.model import Mission
from icedock.missions.validate import validate


def load(
    path: str | Path,
    registry: Registry = REGISTRY,
    provided: Iterable[str] = (),
    text: str | None = None,
    library: bool = False,
) -> Mission:
    """Load and validate a mission (``.xml``: BehaviorTree.CPP XML, else YAML); ``provided``
    names root entries the runtime writes; ``library``: a file of several trees without a main
    tree is one to include (each tree no other calls is checked as if it were the main)."""
    mission, problems = parse(path, text, registry, library)
    problems += validate(mission, registry, provided)
    if problems:
        raise InputError(sorted(problems, key=lambda d: (d.file, d.line, d.column)))
    return mission
