"""Command-line parameter types shared by the commands (no command imports, so any command
module can use them whatever the import order)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import click


class PackagedMission(type(Path())):  # type: ignore[misc]  # PosixPath or WindowsPath
    """The path of a packaged mission that was named, not given as a file: read it, never
    write it (it is the installation's)."""


class MissionPath(click.Path):
    """A mission file, or the name of a packaged one (``basin_docking``, ``basin_docking.xml``,
    ``examples/retry_demo``) when no such file exists here, so every command that reads a
    mission works from any folder (``icedock missions`` lists them)."""

    def __init__(self) -> None:
        super().__init__(dir_okay=False, path_type=Path)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        path = Path(value)
        if not path.exists():
            packaged = Path(str(resources.files("icedock.missions")))
            names = (
                [path]
                if path.suffix in (".yaml", ".yml", ".xml")
                else [path.with_suffix(".yaml"), path.with_suffix(".xml")]
            )
            for name in names:
                if (packaged / name).is_file():
                    return PackagedMission(packaged / name)
        return super().convert(value, param, ctx)
