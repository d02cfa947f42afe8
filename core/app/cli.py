"""The ``icedock`` command line.

Exit status, for every command: 0 ok, 1 the mission failed, timed out or falsely claimed a
docking, 2 bad input (the message on stderr names file and line, or the option), 3 internal
error, 130 interrupted (Ctrl-C, or SIGTERM as ``timeout``, batch systems and ``docker stop``
send it), 141 the reader of the output closed the pipe (``icedock nodes | head``).
"""

from __future__ import annotations

import errno
import functools
import math
import os
import sys
from typing import NoReturn

import click
from icedock import __version__
from icedock.app import entry
from icedock.app.exits import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE
from icedock.config import InputError

# Final: the command modules import these while this module is still loading (it imports them
# at its end), so their types must be declared, not inferred


class PositiveFinite(click.ParamType):
    """A finite number of at least ``minimum`` (a thousandth: 5e-324 s is no time limit anyone
    means), in ``unit`` (click's FloatRange lets nan and inf through)."""

    def __init__(self, unit: str = "seconds", minimum: float = 1e-3):
        self.name, self.minimum = unit, minimum

    def convert(self, value, param, ctx):
        """click's hook: the value as a float, or a usage error naming the option and the unit."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(number) or number < self.minimum:
            self.fail(
                f"{value!r} is not a finite number of {self.name} of at least {self.minimum:g}",
                param,
                ctx,
            )
        return number


def handles_input_errors(fn):
    """Turn :class:`InputError` into its diagnostics on stderr and exit status 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            for d in exc.diagnostics:
                click.echo(f"error: {d}", err=True)
            sys.exit(EXIT_BAD_INPUT)

    return wrapper


class Commands(click.Group):
    """The command group; an interrupt anywhere in a command exits 130 (click's own handling
    prints "Aborted!" and exits 1, which here means a failed mission), a closed output pipe 141
    without a word, as a tool that SIGPIPE ends."""

    def invoke(self, ctx: click.Context):
        """click's hook around the subcommand."""
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            entry.exit_interrupted()
        except BrokenPipeError:
            closed_pipe()
        except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException):
            raise
        except OSError as exc:
            if not no_room(exc):
                entry.internal_error()
            # a full disk or quota, or a failed device, under the output (> /dev/full): the
            # machine's condition, not a bug; the files a command names say so themselves
            click.echo(f"error: cannot write the output: {exc.strerror}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        # a command's lazy import, say, failing: the interrupt's if signalled
        except Exception as exc:
            if isinstance(exc, RuntimeError) and "environment variable MUJOCO_GL" in str(exc):
                # MuJoCo's import refuses a backend it does not know: the user's setting
                click.echo(f"error: {exc} (on Linux: egl, osmesa or glx)", err=True)
                sys.exit(EXIT_BAD_INPUT)
            entry.internal_error()

    def make_context(self, *args, **kwargs):
        """click's hook where ``icedock --help`` and ``--version`` write (click exits 1 when
        their pipe is closed)."""
        try:
            return super().make_context(*args, **kwargs)
        except BrokenPipeError:
            closed_pipe()
        except OSError as exc:
            if not no_room(exc):
                raise
            click.echo(f"error: cannot write the output: {exc.strerror}", err=True)
            sys.exit(EXIT_BAD_INPUT)


def no_room(exc: OSError) -> bool:
    """A full disk or quota, or a failed device: nothing a command can do about it."""
    return exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EIO)


def closed_pipe() -> NoReturn:
    """Exit 141 without a word: the reader of stdout (or stderr) closed its pipe."""
    # the streams' buffers would fail again as Python exits: point them at nothing
    nothing = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        os.dup2(nothing, stream.fileno())
    sys.exit(EXIT_BROKEN_PIPE)


@click.group(cls=Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="icedock")
def main() -> None:
    """icedock: behavior-tree mission executive for autonomous underwater docking."""


from icedock.app import mission_commands  # noqa: E402

mission_commands.register(main)

from icedock.app.run_command import run  # noqa: E402

main.add_command(run)

from icedock.app import catalog_commands  # noqa: E402
from icedock.app.view_command import view  # noqa: E402

main.add_command(view)
catalog_commands.register(main)

from icedock.app import campaign_command  # noqa: E402

main.add_command(campaign_command.campaign_cmd)

from icedock.app.replay_command import eval_localization_cmd, replay_cmd  # noqa: E402

main.add_command(replay_cmd)
main.add_command(eval_localization_cmd)
