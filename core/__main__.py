"""``python -m icedock`` is the ``icedock`` command (named so in its help and completion)."""

from icedock.app.cli import entry

entry()
