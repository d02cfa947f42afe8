"""``icedock view``: open a run's recording in the Rerun viewer, native or in a browser."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click
from icedock.app.exits import EXIT_BAD_INPUT
from icedock.app.params import given

RRD_MAGIC = b"RRF2"  # the first bytes of every .rrd Rerun writes


def _display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _unreadable(recording: Path) -> str | None:
    """Why Rerun's own reader cannot list the recordings in the file (None: it can).  A file
    cut off within its last message (a disk that filled) is read up to it, with a warning."""
    import warnings

    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings():  # a file without a footer (a killed run) is read whole
            warnings.simplefilter("ignore")
            found = RrdReader(recording).recordings()
    except RuntimeError as exc:
        reason = str(exc).removeprefix(f"Failed to read RRD file at {recording}: ")
        if "exceeds file size" not in reason:
            return reason
        click.echo(
            f"warning: {recording} ends within a message ({reason}): the viewer shows what "
            "precedes it",
            err=True,
        )
        return None
    return None if found else "it holds no recording"


@click.command("view")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--web",
    is_flag=True,
    help="serve Rerun's web viewer on localhost (for a machine without a display)",
)
@click.option(
    "--port",
    type=click.IntRange(0, 65535),
    default=9090,
    show_default=True,
    help="the web viewer's HTTP port with --web (0: a free one)",
)
def view(recording: Path, web: bool, port: int) -> None:
    """Open RECORDING (an .rrd from ``icedock run --record``) in the Rerun viewer.

    It opens laid out by the blueprint the run sent (docs/recording.md).  With --web the
    viewer is served on http://127.0.0.1:PORT until Ctrl-C.  Rerun's analytics are off for the
    viewer this starts; your own Rerun configuration is left alone.

    \b
    Examples:
      icedock view out/basin_docking.rrd
      icedock view out/basin_docking.rrd --web --port 9090   # on a machine without a display
    """
    try:
        with recording.open("rb") as f:
            magic = f.read(len(RRD_MAGIC))
    except OSError as exc:
        click.echo(f"error: {recording}: cannot read: {exc.strerror}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    if magic != RRD_MAGIC:
        click.echo(f"error: {recording}: not a Rerun recording (.rrd)", err=True)
        sys.exit(EXIT_BAD_INPUT)
    if given("port") and not web:
        click.echo("error: --port: the web viewer's port; give --web too", err=True)
        sys.exit(EXIT_BAD_INPUT)
    if not web and sys.platform.startswith("linux") and not _display():
        click.echo(
            "error: no display (neither DISPLAY nor WAYLAND_DISPLAY is set) for the native "
            f"viewer; serve it to a browser: icedock view {recording} --web",
            err=True,
        )
        sys.exit(EXIT_BAD_INPUT)
    problem = _unreadable(recording)
    if problem is not None:
        click.echo(f"error: {recording}: not a readable Rerun recording: {problem}", err=True)
        sys.exit(EXIT_BAD_INPUT)
    from icedock.app.recording import (
        LOCAL_ONLY,
        free_port,
        rerun_command,
        rerun_environment,
    )  # rerun loads only here

    command = [*rerun_command(), *LOCAL_ONLY]
    if web:
        try:  # the viewer would exit 1 after printing a panic: a taken port is bad input
            port = free_port(port)
        except OSError as exc:
            click.echo(f"error: --port {port}: cannot serve on it: {exc.strerror}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        grpc = free_port()
        command += [
            "--serve-web",
            "--web-viewer-port",
            str(port),
            "--port",
            str(grpc),
        ]
        click.echo(
            f"Rerun web viewer: http://127.0.0.1:{port}/"
            f"?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy "
            "(Ctrl-C to stop)",
            err=True,
        )
    command.append(str(recording))
    sys.stderr.flush()
    # become the viewer: Ctrl-C, SIGTERM and the exit status are the viewer's own, and no
    # orphaned server is left behind when this process is stopped
    os.execve(command[0], command, rerun_environment())
