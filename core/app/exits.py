"""The exit status of every ``icedock`` command (the README's table): 0 ok, 1 the mission failed,
timed out or falsely claimed a docking, 2 bad input, 3 internal error, 130 interrupted, 141 the
reader of its output closed the pipe."""

from typing import Final

EXIT_OK: Final = 0
EXIT_FAILURE: Final = 1
EXIT_BAD_INPUT: Final = 2
EXIT_INTERNAL: Final = 3
EXIT_INTERRUPTED: Final = 130  # 128 + SIGINT, as shells report a process ended by Ctrl-C
EXIT_BROKEN_PIPE: Final = 141  # 128 + SIGPIPE, as a tool ended by `| head` reports
