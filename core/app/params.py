"""Command-line parameter types and checks shared by the commands (no command imports, so any
command module can use them whatever the import order)."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from importlib import resources
from pathlib import Path
from typing import Any

import click
from icedock.app.exits import EXIT_BAD_INPUT


class PackagedMission(type(Path())):  # type: ignore[misc]  # PosixPath or WindowsPath
    """The path of a packaged mission that was named, not given as a file: read it, never
    write it (it is the installation's)."""

    @property
    def packaged_name(self) -> str:
        """Its name among the packaged missions (``examples/retry_demo.yaml``): what runs it
        again on any installation, where its path is this one's."""
        return self.relative_to(str(resources.files("icedock.missions"))).as_posix()


def mission_label(file: Path) -> str:
    """How a summary, a log or a message names a mission: a packaged one by its packaged
    name, a file by its path as given."""
    return file.packaged_name if isinstance(file, PackagedMission) else str(file)


class PathOption(click.Path):
    """click's Path (``path_type=Path``) that also refuses an empty value, which Path() reads
    as ".", and — for a file — a value ending in "/", which names a folder: an audit had
    ``--faults ""`` reported as '.:1:1: Is a directory' and ``-o out/`` write a file 'out'."""

    def __init__(self, *, regular: bool = False, **kwargs: Any) -> None:
        super().__init__(path_type=Path, **kwargs)
        self.regular = regular

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str):
            if not value.strip():
                self.fail("an empty path", param, ctx)
            if not self.dir_okay and value.endswith(("/", os.sep)):
                self.fail(f"{value!r} ends with '/', so it names a folder: give a file", param, ctx)
        path = Path(value)
        try:  # a name too long, a link to itself: said now, not a traceback where it is used
            path.resolve()
            exists = path.exists()
        except (OSError, RuntimeError) as exc:
            why = getattr(exc, "strerror", None) or "a loop of symbolic links"
            self.fail(f"{value}: {why}", param, ctx)
        # an input is read more than once (checked, then flown, logged, keyed): a pipe gives
        # its text to the first read only, and a campaign given --faults <(...) flew unfaulted
        if self.regular and exists and not (path.is_file() or path.is_dir()):
            self.fail(
                f"{value} is not a regular file (a pipe?): icedock reads its inputs more than once;"
                " write it to a file",
                param,
                ctx,
            )
        return super().convert(value, param, ctx)


FILE = PathOption(dir_okay=False)
INPUT_FILE = PathOption(dir_okay=False, regular=True)  # read, not written
FOLDER = PathOption(file_okay=False)
# a seed is stored as an SQLite INTEGER (a campaign's) and written to summaries: 64-bit signed
SEED = click.IntRange(min=0, max=2**63 - 1)


class MissionPath(PathOption):
    """A mission file, or the name of a packaged one (``basin_docking``, ``basin_docking.xml``,
    ``examples/retry_demo``) when no such file exists here, so every command that reads a
    mission works from any folder (``icedock missions`` lists them)."""

    def __init__(self) -> None:
        super().__init__(dir_okay=False, regular=True)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        path = Path(value)
        try:
            absent = bool(str(value).strip()) and not path.exists()
        except OSError:  # a name too long: PathOption says so
            absent = False
        if absent:
            packaged = Path(str(resources.files("icedock.missions")))
            # as named in a clone (missions/basin_docking.yaml) too: the README's commands
            # then work from any folder
            inside = Path(*path.parts[1:]) if path.parts[:1] == ("missions",) else path
            names = (
                [inside]
                if inside.suffix in (".yaml", ".yml", ".xml")
                else [inside.with_suffix(".yaml"), inside.with_suffix(".xml")]
            )
            for name in names:
                if str(name) != "." and (packaged / name).is_file():
                    return PackagedMission(packaged / name)
        return super().convert(value, param, ctx)


def file_in_the_way(folder: Path) -> str | None:
    """Why ``folder`` cannot be made: a file where one of its folders would be (mkdir says only
    "File exists"); None when nothing is in the way."""
    for p in (folder, *folder.parents):
        if p.exists():
            return None if p.is_dir() else f"{p} is a file, not a folder"
    return None


def check_writable(option: str, path: Path, *, folder: bool = False) -> None:
    """Exit 2 now, not after a long run whose result would be lost, if ``path`` (a file, or
    with ``folder`` a folder to write into) cannot be written.  The real test, leaving the disk
    as it was: a command refused for bad input writes nothing, not even the folders."""
    into = path if folder else path.parent
    missing = [p for p in (into, *into.parents) if not p.exists()]  # deepest first
    existed = path.exists()
    try:
        into.mkdir(parents=True, exist_ok=True)
        if folder:
            tempfile.TemporaryFile(dir=into).close()  # leaves no file
        else:
            path.open("a").close()
            if path.is_file():  # written as a file renamed over it, in the folder it is in
                tempfile.TemporaryFile(dir=path.resolve().parent).close()
    except OSError as exc:
        why = file_in_the_way(into) or exc.strerror or exc
        click.echo(f"error: {option} {path}: cannot write: {why}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    finally:
        undo = [] if existed or folder else [path.unlink]
        for step in undo + [made.rmdir for made in missing]:  # a folder only if empty: another
            with contextlib.suppress(OSError):  # command may be writing into it
                step()


def given(option: str) -> bool:
    """Whether the user gave the current command's parameter ``option`` on the command line
    (not its default)."""
    source = click.get_current_context().get_parameter_source(option)
    return source == click.core.ParameterSource.COMMANDLINE


def say_rig_keys(path: Path) -> None:
    """A note on stderr for each key of a localization file the vehicle's rig overrides."""
    from icedock.estimation.config import rig_keys_in

    for note in rig_keys_in(path):
        click.echo(f"note: {path}:{note}", err=True)
