"""Mission commands of the ``icedock`` CLI: validate, nodes, tree, schema, fmt, tick, import-xml,
export-xml.  Every command that reads a mission takes YAML or BehaviorTree.CPP XML (by suffix).

Every command reads and checks everything before writing anything, so bad input (exit 2, the
problems on stderr) never leaves half an output behind; any other exception is an internal
error (exit 3), reported in one line rather than as a traceback.

``icedock.app.cli`` imports this module at its end and calls :func:`register`; this module
reaches back into ``cli`` only when a command runs, so it can be imported in either order.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import tempfile
from pathlib import Path

import click
from icedock.behaviors.node import Status
from icedock.behaviors.ports import REQUIRED
from icedock.behaviors.registry import REGISTRY
from icedock.config import Diagnostic, InputError
from icedock.missions import load, xml
from icedock.missions.canonical import dump
from icedock.missions.executive import Executive
from icedock.missions.render import dot_tree, text_tree
from icedock.missions.schema import mission_schema
from ruamel.yaml import YAML

_FILE = click.Path(dir_okay=False, path_type=Path)


def _command(fn):
    """Exit 2 for bad input (via ``cli.handles_input_errors``), 3 for anything unexpected."""

    @functools.wraps(fn)
    def guarded(*args, **kwargs):
        from icedock.app import cli

        try:
            return cli.handles_input_errors(fn)(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException):
            raise
        except Exception as exc:
            click.echo(f"internal error: {type(exc).__name__}: {exc}", err=True)
            sys.exit(cli.EXIT_INTERNAL)

    return guarded


def _write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` all at once (a temporary file renamed over it), creating its
    folder, with the mode a plain ``open`` would give (mkstemp's 0600 ignores the umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _emit(text: str, output: Path | None) -> None:
    if output is None:
        click.echo(text, nl=False)
    else:
        _write_atomically(output, text)


@click.command("validate")
@click.argument("files", nargs=-1, required=True, type=_FILE)
@_command
def validate_cmd(files: tuple[Path, ...]) -> None:
    """Check mission files; report every problem with file, line and column."""
    problems: list[Diagnostic] = []
    for f in files:
        try:
            load(f)
            click.echo(f"{f}: ok")  # the good files are listed whatever the others say
        except InputError as exc:
            problems += exc.diagnostics
    if problems:
        raise InputError(problems)


def _port_line(port) -> str:
    bits = [port.direction.value, port.type.describe()]
    if port.unit:
        bits.append(port.unit)
    if not port.required and port.default is not None:
        bits.append(f"default {json.dumps(port.default)}")
    elif port.default is REQUIRED:
        bits.append("required")
    return f"    {port.name} ({', '.join(bits)})" + (
        f": {port.description}" if port.description else ""
    )


@click.command("nodes")
@_command
def nodes_cmd() -> None:
    """Reference of every node type: kind, children, ports."""
    for model in REGISTRY.models():
        click.echo(f"{model.id} ({model.kind.value}, {model.children_text()})")
        click.echo(f"    {model.description}")
        for port in model.ports.values():
            click.echo(_port_line(port))
        if model.open_ports:
            click.echo(
                "    <entry> (input): remaps the subtree's entry to {key} of the caller, or sets it"
            )
        click.echo()


@click.command("tree")
@click.argument("file", type=_FILE)
@click.option("--dot", is_flag=True, help="Graphviz DOT instead of text.")
@_command
def tree_cmd(file: Path, dot: bool) -> None:
    """Print the mission's main tree, subtrees expanded."""
    mission = load(file)
    click.echo(dot_tree(mission) if dot else text_tree(mission), nl=False)


@click.command("schema")
@click.option("-o", "--output", type=_FILE, help="Write to this file instead of stdout.")
@_command
def schema_cmd(output: Path | None) -> None:
    """JSON Schema of mission files, for editors."""
    _emit(json.dumps(mission_schema(), indent=2) + "\n", output)


@click.command("fmt")
@click.argument("file", type=_FILE)
@_command
def fmt_cmd(file: Path) -> None:
    """Print the mission in canonical form (comments are dropped)."""
    click.echo(dump(load(file)), nl=False)


@click.command("import-xml")
@click.argument("file", type=_FILE)
@click.option("-o", "--output", type=_FILE, help="Write the YAML to this file instead of stdout.")
@_command
def import_xml_cmd(file: Path, output: Path | None) -> None:
    """Convert a BehaviorTree.CPP 4 / Groot2 XML mission to YAML (canonical form)."""
    _emit(dump(load(file)), output)


@click.command("export-xml")
@click.argument("file", type=_FILE)
@click.option("-o", "--output", type=_FILE, help="Write the XML to this file instead of stdout.")
@_command
def export_xml_cmd(file: Path, output: Path | None) -> None:
    """Write a mission as BehaviorTree.CPP 4 XML, with a <TreeNodesModel> of icedock's nodes
    for Groot2."""
    _emit(xml.dump(load(file)), output)


def _assignment(text: str) -> tuple[str, object]:
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise InputError([Diagnostic("--set", 1, 1, f"expected key=value, got {text!r}")])
    value = YAML(typ="safe").load(raw) if raw else ""
    return key, value


@click.command("tick")
@click.argument("file", type=_FILE)
@click.option(
    "--step-ms",
    default=100,
    show_default=True,
    type=click.IntRange(min=1),
    help="Clock step per tick.",
)
@click.option("--max-ticks", default=10_000, show_default=True, type=click.IntRange(min=1))
@click.option(
    "--set",
    "assignments",
    multiple=True,
    metavar="KEY=VALUE",
    help="Initial root blackboard entry.",
)
@_command
def tick_cmd(file: Path, step_ms: int, max_ticks: int, assignments: tuple[str, ...]) -> None:
    """Run a tree of built-in nodes without a vehicle, on a clock advancing --step-ms per tick.

    Prints the final status and the root blackboard, and on stderr the script errors that failed
    nodes; exits 1 if the tree failed or was still running after --max-ticks.
    """
    blackboard = dict(_assignment(a) for a in assignments)
    with Executive.from_file(file, blackboard=blackboard) as ex:
        status = ex.run(step_ms / 1000.0, max_ticks)
        click.echo(f"status: {status.value}")
        click.echo(f"ticks: {ex.ticks}")
        click.echo(f"time: {ex.clock.now():g} s")
        click.echo("blackboard:")
        for key, value in ex.blackboard().items():
            click.echo(f"  {key}: {json.dumps(value, default=str)}")
        for fault in ex.faults:
            click.echo(f"fault: {fault}", err=True)
    from icedock.app import cli

    sys.exit(cli.EXIT_OK if status in (Status.SUCCESS, Status.SKIPPED) else cli.EXIT_FAILURE)


def register(group: click.Group) -> None:
    """Add the mission-file commands (validate, nodes, tree, schema, fmt, tick, import-xml,
    export-xml) to the ``icedock`` group."""
    for command in (
        validate_cmd,
        nodes_cmd,
        tree_cmd,
        schema_cmd,
        fmt_cmd,
        tick_cmd,
        import_xml_cmd,
        export_xml_cmd,
    ):
        group.add_command(command)
