"""The ``icedock`` program's first code: Ctrl-C and SIGTERM are interrupts before anything heavy
is imported, so one in the first second (click, numpy, later MuJoCo) is exit 130 like any other,
not a traceback or a process killed without a word."""

from __future__ import annotations

import signal
import sys
from typing import NoReturn

from icedock.app.exits import EXIT_INTERNAL, EXIT_INTERRUPTED

# set by a signal: an import it broke may surface as ImportError (MuJoCo's "initialization
# failed"), which is then the interrupt's, not a bug
interrupted = False


def internal_error(brief: bool = False) -> NoReturn:
    """Exit 3 for the exception being handled, with its traceback (``brief``: its type and
    message) — or 130 when a signal caused it: an interrupt inside an import or a class body
    can surface as another exception (MuJoCo's ImportError, Python 3.11's RuntimeError from
    ``__set_name__``)."""
    import traceback

    if interrupted:
        exit_interrupted()
    exc = sys.exc_info()[1]
    text = f"{type(exc).__name__}: {exc}" if brief else "\n" + traceback.format_exc()
    print(f"internal error: {text}".rstrip(), file=sys.stderr)
    sys.exit(EXIT_INTERNAL)


def exit_interrupted() -> NoReturn:
    """Say so and exit 130: the one way every command ends on Ctrl-C or SIGTERM."""
    print("interrupted", file=sys.stderr)
    sys.exit(EXIT_INTERRUPTED)


def _interrupt(signum, frame):
    global interrupted
    interrupted = True
    raise KeyboardInterrupt


def main() -> None:
    """SIGTERM is an interrupt, like Ctrl-C, so that a killed run still closes its recording
    and writes its summary and a killed campaign stops its workers (without this they would
    run on, orphaned, for the rest of their series).  A SIGINT the caller ignores stays ignored
    (a job started in the background)."""
    signal.signal(signal.SIGTERM, _interrupt)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)
    try:
        from icedock.app.cli import main as cli
    except KeyboardInterrupt:
        exit_interrupted()
    except Exception:
        internal_error()
    try:
        cli(prog_name="icedock")
    except BrokenPipeError:  # click's own report of an option error, into a closed pipe
        from icedock.app.cli import closed_pipe

        closed_pipe()
