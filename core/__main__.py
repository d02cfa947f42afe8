"""``python -m icedock`` is the ``icedock`` command (named so in its help and completion)."""

from icedock.app.entry import main

main()
