"""Mission commands of the ``icedock`` CLI: validate, nodes, tree, schema, fmt, tick, import-xml,
export-xml.  Every command that reads a mission takes YAML or BehaviorTree.CPP XML (by suffix).

Every command reads and checks everything before writing anything, so bad input (exit 2, the
problems on stderr) never leaves half an output behind; any other exception is an internal
error (exit 3), reported in one line rather than as a traceback.

``icedock.app.cli`` imports this module at its end and calls :func:`register`; this module
reaches back into ``cli`` only when a command runs, so it can be imported in either order.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import stat
import sys
import tempfile
from pathlib import Path

import click
from icedock.app import exits, jsonout
from icedock.app.entry import internal_error
from icedock.app.params import (
    FILE,
    MissionPath,
    PackagedMission,
    file_in_the_way,
    given,
    mission_label,
)
from icedock.behaviors.node import Status
from icedock.behaviors.ports import REQUIRED, Port, is_key
from icedock.behaviors.registry import REGISTRY
from icedock.config import Diagnostic, InputError
from icedock.missions import load, xml
from icedock.missions.canonical import attached, formatted
from icedock.missions.executive import Executive
from icedock.missions.model import Include, Mission
from icedock.missions.render import dot_tree, text_tree
from icedock.missions.schema import mission_schema
from ruamel.yaml import YAML


def _command(fn):
    """Exit 2 for bad input (via ``cli.handles_input_errors``), 3 for anything unexpected."""

    @functools.wraps(fn)
    def guarded(*args, **kwargs):
        from icedock.app import cli

        try:
            return cli.handles_input_errors(fn)(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException, BrokenPipeError):
            raise
        except OSError as exc:
            if cli.no_room(exc):
                raise  # said by the command group: the machine's condition, exit 2
            internal_error(brief=True)
        except Exception:
            internal_error(brief=True)

    return guarded


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` all at once (a temporary file renamed over it), creating its
    folder, with the mode a plain ``open`` would give (mkstemp's 0600 ignores the umask), or
    the mode of the file it replaces (``fmt -i`` of a 0600 file keeps it 0600).  A
    symbolic link's target is written, and what is not a regular file (a pipe, a device) is
    written into, not replaced.  A path that cannot be written is bad input."""
    try:
        # a pipe or device as named (/dev/stdout: resolved, it is /proc/PID/fd/pipe:[N], which
        # cannot be opened by that name)
        if path.exists() and not path.is_file():
            with path.open("w") as f:
                f.write(text)
            return
        path = path.resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        mode = stat.S_IMODE(path.stat().st_mode) if path.exists() else None
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    except (OSError, RuntimeError) as exc:  # RuntimeError: a loop of symbolic links
        why = file_in_the_way(path.parent) or getattr(exc, "strerror", None) or exc
        raise InputError([Diagnostic(str(path), 0, 0, f"cannot write: {why}")]) from None
    try:
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.fchmod(fd, mode)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _output_is_read_as(output: Path | None, xml: bool) -> None:
    """The file written can be read back: icedock (and Groot2) read ``.xml`` as XML, any other
    name as YAML, so YAML must not go into a ``.xml`` file nor XML into another."""
    if output is not None and (output.suffix == ".xml") != xml:
        wanted = "name it .xml" if xml else "name it .yaml (a .xml file is read as XML)"
        raise InputError(
            [
                Diagnostic(
                    str(output),
                    0,
                    0,
                    f"-o: this writes {'XML' if xml else 'YAML'}, which no command would read"
                    f" back from {output.name}: {wanted}",
                )
            ]
        )


def _emit(text: str, output: Path | None) -> None:
    if output is None:
        click.echo(text, nl=False)
    else:
        write_atomically(output, text)


@click.command("validate")
@click.argument("files", nargs=-1, required=True, type=MissionPath())
@click.option("--json", "as_json", is_flag=True, help="Print one JSON report of all files.")
@_command
def validate_cmd(files: tuple[Path, ...], as_json: bool) -> None:
    """Check mission files; report every problem with file, line and column.

    \b
    Examples:
      icedock validate mission.yaml other.xml
      icedock validate --json missions/*.yaml > report.json

    With --json, stdout is one report, [{"file", "ok", "problems": [{"file", "line", "column",
    "message"}]}], and the exit status is still 2 when any file has a problem.
    """
    problems: list[Diagnostic] = []
    report = []
    for f in files:
        try:
            mission = load(f, library=True)
            if mission.scenario is not None:  # what run will fly it in, named where it is
                from icedock.app.mission_scenario import load_run_scenario

                load_run_scenario(mission, None)
            found: list[Diagnostic] = []
            if not as_json:
                click.echo(f"{mission_label(f)}: ok")  # the good listed whatever the others say
        except InputError as exc:
            found = list(exc.diagnostics)
        problems += found
        report.append(
            {
                "file": mission_label(f),
                "ok": not found,
                "problems": [dataclasses.asdict(d) for d in found],
            }
        )
    if as_json:
        click.echo(json.dumps(report, indent=2))
        if problems:
            sys.exit(exits.EXIT_BAD_INPUT)
    elif problems:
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


def _port_dict(port: Port) -> dict[str, object]:
    """A port as the JSON and markdown references show it."""
    default = None if port.default is REQUIRED else port.default
    return {
        "name": port.name,
        "direction": port.direction.value,
        "type": port.type.describe(),
        "unit": port.unit,
        "required": port.default is REQUIRED,
        "default": default,
        "description": port.description,
    }


@click.command("nodes")
@click.argument("names", nargs=-1)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["text", "json", "markdown"]),
    default="text",
    show_default=True,
    help="text for reading, json for tools, markdown for docs.",
)
@click.option("--json", "as_json", is_flag=True, help="--format json, as other commands say it")
@_command
def nodes_cmd(names: tuple[str, ...], fmt: str, as_json: bool) -> None:
    """Reference of every node type (or of NAMES): kind, children, ports.

    Examples: icedock nodes StartDocking; icedock nodes --format markdown > nodes.md
    """
    if as_json and fmt not in ("text", "json") and given("fmt"):
        raise click.UsageError(f"--json and --format {fmt} ask for two formats: give one")
    fmt = "json" if as_json else fmt
    unknown = [n for n in names if REGISTRY.get(n) is None]
    if unknown:
        from icedock.config import did_you_mean

        raise InputError(
            [
                Diagnostic(
                    "nodes", 0, 0, f"unknown node type {n!r}" + did_you_mean(n, REGISTRY.ids())
                )
                for n in unknown
            ]
        )
    models = [m for m in map(REGISTRY.get, names) if m is not None] if names else REGISTRY.models()
    if fmt == "json":
        click.echo(
            json.dumps(
                [
                    {
                        "id": m.id,
                        "kind": m.kind.value,
                        "checker": _is_checker(m),  # an Action a DockingConditions takes
                        "children": m.children_text(),
                        "description": m.description,
                        "ports": [_port_dict(p) for p in m.ports.values()],
                    }
                    for m in models
                ],
                indent=2,
                default=str,
            )
        )
        return
    for model in models:
        if fmt == "markdown":
            click.echo(f"### {model.id}\n\n{_kind(model)}. {model.description}\n")
            if model.ports:
                click.echo("| port | direction | type | unit | default | description |")
                click.echo("| --- | --- | --- | --- | --- | --- |")
                for p in model.ports.values():
                    d = _port_dict(p)
                    default = "required" if d["required"] else json.dumps(d["default"], default=str)
                    cells = [
                        f"`{p.name}`",
                        p.direction.value,
                        p.type.describe(),
                        p.unit,
                        default,
                        p.description,
                    ]
                    click.echo("| " + " | ".join(cells) + " |")
            click.echo()
            continue
        click.echo(f"{model.id} ({_kind(model)})")
        click.echo(f"    {model.description}")
        for port in model.ports.values():
            click.echo(_port_line(port))
        if model.open_ports:
            click.echo(
                "    <entry> (input): remaps the subtree's entry to {key} of the caller, or sets it"
            )
        click.echo()


def _kind(model) -> str:
    """``Action, a score checker, no children``: the node's kind and children, in words."""
    checker = ", a score checker" if _is_checker(model) else ""
    return f"{model.kind.value}{checker}, {model.children_text()}"


def _is_checker(model) -> bool:
    """Whether the node is a docking-condition checker (BT.CPP sees an Action)."""
    from icedock.behaviors.scores import ScoreChecker

    return issubclass(model.cls, ScoreChecker)


@click.command("tree")
@click.argument("file", type=MissionPath())
@click.option("--dot", is_flag=True, help="Graphviz DOT instead of text.")
@_command
def tree_cmd(file: Path, dot: bool) -> None:
    """Print the mission's main tree, subtrees expanded.

    \b
    Examples:
      icedock tree basin_docking
      icedock tree mission.yaml --dot | dot -Tsvg > tree.svg
    """
    mission = load(file)
    click.echo(dot_tree(mission) if dot else text_tree(mission), nl=False)


@click.command("schema")
@click.option("-o", "--output", type=FILE, help="Write to this file instead of stdout.")
@_command
def schema_cmd(output: Path | None) -> None:
    """JSON Schema of mission files, for editors.

    \b
    Example (VS Code's YAML extension: "yaml.schemas": {"mission.schema.json": "missions/*.yaml"}):
      icedock schema -o mission.schema.json
    """
    _emit(json.dumps(mission_schema(), indent=2) + "\n", output)


@click.command("fmt")
@click.argument("files", nargs=-1, required=True, type=MissionPath())
@click.option(
    "--check",
    is_flag=True,
    help="Write nothing; list the files not in canonical form and exit 1 if there are any "
    "(for CI and pre-commit).",
)
@click.option(
    "--diff",
    "show_diff",
    is_flag=True,
    help="Print a unified diff of what would change; exit 1 if any.",
)
@click.option(
    "-i",
    "--in-place",
    is_flag=True,
    help="Rewrite the files that change, comments kept (YAML only).",
)
@_command
def fmt_cmd(files: tuple[Path, ...], check: bool, show_diff: bool, in_place: bool) -> None:
    """Print a mission in canonical form (docs/missions.md), its comments kept: each travels
    with the node on the line after it, or stays at the end of its node's line.  An XML mission
    prints as canonical YAML.

    \b
    Examples:
      icedock fmt mission.yaml              # print the canonical form
      icedock fmt --check missions/*.yaml   # exit 1 if any would change (CI, pre-commit)
      icedock fmt --diff mission.yaml       # what would change
      icedock fmt -i mission.yaml           # rewrite it
    """
    import difflib

    modes = sum((check, show_diff, in_place))
    if modes > 1:
        raise click.UsageError("--check, --diff and -i exclude each other")
    if modes == 0 and len(files) > 1:
        raise click.UsageError("give one FILE to print, or --check, --diff or -i for several")
    xml_files = [f for f in files if f.suffix == ".xml"]
    if modes and xml_files:
        raise InputError(
            [
                Diagnostic(
                    str(f),
                    1,
                    1,
                    "fmt --check, --diff and -i work on YAML missions "
                    "(icedock import-xml converts this one)",
                )
                for f in xml_files
            ]
        )
    named = [f for f in files if isinstance(f, PackagedMission)]
    if in_place and named:
        raise InputError(
            [
                Diagnostic(
                    f.name,
                    0,
                    0,
                    f"a packaged mission ({f}), named and not given as a file: -i leaves the "
                    f"installation alone; to edit it, icedock fmt {f.stem} > {f.name}",
                )
                for f in named
            ]
        )
    texts: dict[Path, tuple[str, str]] = {}  # all read and formatted before anything is written
    for f in files:
        mission = load(f, library=True)
        source = f.read_text(encoding="utf-8")
        # an XML file is printed only (refused above otherwise), with its comments in YAML
        texts[f] = ("" if f.suffix == ".xml" else source, formatted(mission, source))
    if modes == 0:
        click.echo(texts[files[0]][1], nl=False)
        return
    changed = [f for f, (source, text) in texts.items() if source != text]
    for f in changed:
        source, text = texts[f]
        if in_place:
            write_atomically(f, text)
            click.echo(f"reformatted {f}")
        elif show_diff:
            click.echo(
                "".join(
                    difflib.unified_diff(
                        source.splitlines(keepends=True),
                        text.splitlines(keepends=True),
                        f"{f}",
                        f"{f} (formatted)",
                    )
                ),
                nl=False,
            )
        else:
            click.echo(f"would reformat {f}")
    if not in_place:
        unchanged = len(files) - len(changed)
        click.echo(f"{len(changed)} would change, {unchanged} already formatted", err=True)
        if changed:
            sys.exit(exits.EXIT_FAILURE)


def _moved(mission: Mission, output: Path | None) -> Mission:
    """The mission as written to ``output``: relative include paths, and a scenario file beside
    the mission, rewritten to name the same files from the output's folder.  Printed, they stay
    as written (relative to the mission's folder)."""
    if output is None:
        return mission
    source, target = Path(mission.file).parent.resolve(), output.parent.resolve()
    if source == target:
        return mission

    def moved(path: str) -> str:
        return path if Path(path).is_absolute() else os.path.relpath(source / path, target)

    from icedock.app.mission_scenario import file_beside

    scenario = mission.scenario
    found = file_beside(scenario, source) if scenario else None  # as a run finds it
    if scenario and found is not None:
        scenario = moved(scenario.removesuffix(found[1])) + found[1]
    includes = [dataclasses.replace(i, path=moved(i.path)) for i in mission.includes]
    return dataclasses.replace(mission, includes=includes, scenario=scenario)


_MOVED_HELP = (
    "Relative include paths (and a scenario file beside the mission) are rewritten to name"
    " the same files from the folder of -o; on stdout they stay as written."
)


@click.command("import-xml", epilog=_MOVED_HELP)
@click.argument("file", type=MissionPath())
@click.option("-o", "--output", type=FILE, help="Write the YAML to this file instead of stdout.")
@_command
def import_xml_cmd(file: Path, output: Path | None) -> None:
    """Convert a BehaviorTree.CPP 4 / Groot2 XML mission to YAML (canonical form).

    \b
    Example:
      icedock import-xml groot_tree.xml -o mission.yaml
    """
    if file.suffix != ".xml":  # load() would read it as YAML and this would be fmt
        raise InputError(
            [
                Diagnostic(
                    str(file),
                    0,
                    0,
                    "import-xml reads a BehaviorTree.CPP XML file (.xml); this is a YAML "
                    f"mission (icedock fmt {mission_label(file)} prints it in canonical form)",
                )
            ]
        )
    mission = load(file, library=True)
    _output_is_read_as(output, xml=False)
    mission = dataclasses.replace(mission, includes=[_from_yaml(i, file) for i in mission.includes])
    _emit(formatted(_moved(mission, output), file.read_text(encoding="utf-8")), output)


def _from_yaml(include: Include, file: Path) -> Include:
    """An include of ``X.xml`` as ``X.yaml`` where that file is beside it: the YAML export-xml
    made X.xml from (so YAML -> XML -> YAML gives the file back); else as it is."""
    p = Path(include.path)
    yaml = p.with_suffix(".yaml")
    found = (yaml if yaml.is_absolute() else file.parent / yaml).is_file()
    return dataclasses.replace(include, path=str(yaml)) if p.suffix == ".xml" and found else include


@click.command("export-xml", epilog=_MOVED_HELP)
@click.argument("file", type=MissionPath())
@click.option("-o", "--output", type=FILE, help="Write the XML to this file instead of stdout.")
@_command
def export_xml_cmd(file: Path, output: Path | None) -> None:
    """Write a mission as BehaviorTree.CPP 4 XML, with a <TreeNodesModel> of icedock's nodes
    and of the subtrees it calls, for Groot2.  A YAML include becomes the XML file exported
    next to it (export that file too).

    \b
    Example:
      icedock export-xml mission.yaml -o mission.xml
    """
    mission = load(file, library=True)
    _output_is_read_as(output, xml=True)
    notes = attached(mission, file.read_text(encoding="utf-8")) if file.suffix != ".xml" else None
    _emit(xml.dump(_moved(mission, output), notes=notes), output)
    folder = Path(mission.file).parent
    for include in mission.includes:  # the file BT.CPP will read must be exported too
        exported = xml.include_path(include.path)
        if exported != include.path and not (folder / exported).is_file():
            click.echo(
                f"note: {include.path} is included as {exported}, which does not exist yet:"
                f" icedock export-xml {folder / include.path} -o {folder / exported}",
                err=True,
            )


def _assignment(text: str) -> tuple[str, object]:
    key, sep, raw = text.partition("=")
    if not sep or not is_key(key):
        raise InputError(
            [
                Diagnostic(
                    "--set",
                    0,
                    0,
                    f"expected key=value with a blackboard key (a letter or _, then letters, "
                    f"digits or _; @ first for the root's), got {text!r}",
                )
            ]
        )
    return key, _set_value(raw)


def _set_value(raw: str) -> object:
    """A --set value as YAML reads it when that is a number, boolean, string or list of them
    (``n=3``, ``path=[[1, 0, 2, 0]]``), else the text as given (``at=@home``, ``x=[1,2``), as
    BT.CPP keeps every value as text until a port converts it."""
    try:
        value = YAML(typ="safe").load(raw)
    except Exception:  # noqa: BLE001 — any YAML it cannot read (syntax, tags, aliases) is text
        return raw

    stack, seen = [value], set()
    while stack:  # not recursive: YAML's anchors can make a list that holds itself
        v = stack.pop()
        if isinstance(v, list):
            if id(v) in seen:
                return raw
            seen.add(id(v))
            stack += v
        elif not isinstance(v, (str, int, float, bool)):
            return raw
    return value


@click.command("tick")
@click.argument("file", type=MissionPath())
@click.option(
    "--step-ms",
    default=100,
    show_default=True,
    type=click.IntRange(min=1, max=10**9),  # 11.6 days a tick: beyond, a slip
    help="Clock step per tick.",
)
@click.option(
    "--max-ticks",
    default=10_000,
    show_default=True,
    type=click.IntRange(min=1),
    help="Stop after this many ticks if the tree is still running (exit 1).",
)
@click.option(
    "--set",
    "assignments",
    multiple=True,
    metavar="KEY=VALUE",
    help="Initial root blackboard entry.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as one JSON object.")
@_command
def tick_cmd(
    file: Path, step_ms: int, max_ticks: int, assignments: tuple[str, ...], as_json: bool
) -> None:
    """Run a tree of built-in nodes without a vehicle, on a clock advancing --step-ms per tick.

    Prints the final status and the root blackboard, and on stderr the faults (a script error,
    an entry read before it was written) that failed nodes; exits 3 if there were any, as
    icedock run does, else 1 if the tree failed or was still running after --max-ticks.
    With --json: {"status", "ticks", "time_s", "blackboard", "faults"} on stdout.
    Example: icedock tick examples/retry_demo --set attempts=2
    """
    blackboard = dict(_assignment(a) for a in assignments)
    with Executive.from_file(file, blackboard=blackboard) as ex:
        status = ex.run(step_ms / 1000.0, max_ticks)
        if as_json:
            result = {
                "status": status.value,
                "ticks": ex.ticks,
                "time_s": ex.clock.now(),
                "blackboard": ex.blackboard(),
                "faults": [str(f) for f in ex.faults],
            }
            click.echo(jsonout.dumps(result, indent=2, default=str))
        else:
            click.echo(f"status: {status.value}")
            click.echo(f"ticks: {ex.ticks}")
            click.echo(f"time: {ex.clock.now():g} s")
            click.echo("blackboard:")
            for key, value in ex.blackboard().items():
                click.echo(f"  {key}: {json.dumps(value, default=str)}")
            for fault in ex.faults:
                click.echo(f"fault: {fault}", err=True)
    if ex.faults:  # the tree went on in another branch: its status is not the tree's own
        sys.exit(exits.EXIT_INTERNAL)
    sys.exit(exits.EXIT_OK if status in (Status.SUCCESS, Status.SKIPPED) else exits.EXIT_FAILURE)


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
